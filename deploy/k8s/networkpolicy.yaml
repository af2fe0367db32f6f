# Who may reach the bailando pods: gRPC (50051) and the HTTP/JSON gateway with the web page (8080)
# from anywhere the Service is exposed to, metrics and the probes (9090) only from the monitoring
# namespace (Prometheus, the adapter); the kubelet's probes of /livez and /readyz come from the
# node and are not subject to NetworkPolicy. No egress at all: the server
# loads its model from the image (or a volume) and calls nothing.
apiVersion: networking.k8s.io/v1
kind: NetworkPolicy
metadata:
  name: bailando
  labels:
    app.kubernetes.io/name: bailando
spec:
  podSelector:
    matchLabels:
      app.kubernetes.io/name: bailando
      app.kubernetes.io/component: server
  policyTypes: ["Ingress", "Egress"]
  ingress:
    - ports:
        - port: 50051
          protocol: TCP
        - port: 8080
          protocol: TCP
    - from:
        - namespaceSelector:
            matchLabels:
              kubernetes.io/metadata.name: monitoring
      ports:
        - port: 9090
          protocol: TCP
  egress: []
