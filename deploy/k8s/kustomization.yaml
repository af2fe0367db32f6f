# kubectl apply -k deploy/k8s   (the adapter rule and the PodMonitor go to the monitoring stack:
# apply them separately, see docs/deployment.md)
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
resources:
  - deployment.yaml
  - service.yaml
  - pdb.yaml
  - hpa.yaml
  - networkpolicy.yaml
images:
  - name: bailando
    newName: registry.example.com/bailando
    newTag: "0.2.0"
