# Prometheus Operator: scrape every server pod's metrics port (needed by the HPA's adapter rule).
# Without the operator, the prometheus.io/* pod annotations of deployment.yaml serve the same.
apiVersion: monitoring.coreos.com/v1
kind: PodMonitor
metadata:
  name: bailando-server
spec:
  selector:
    matchLabels:
      app.kubernetes.io/name: bailando
      app.kubernetes.io/component: server
  podMetricsEndpoints:
    - port: metrics
      path: /metrics
      interval: 15s
