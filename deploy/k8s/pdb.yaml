# Voluntary disruptions (node drains, upgrades) take one replica at a time, each draining its
# streams first (terminationGracePeriodSeconds in deployment.yaml).
apiVersion: policy/v1
kind: PodDisruptionBudget
metadata:
  name: bailando-server
spec:
  maxUnavailable: 1
  selector:
    matchLabels:
      app.kubernetes.io/name: bailando
      app.kubernetes.io/component: server
