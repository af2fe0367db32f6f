# prometheus-adapter rule that turns the scraped gauge bailando_queued_streams{namespace,pod}
# into the custom metric the HPA reads (custom.metrics.k8s.io, Pods metric
# "bailando_queued_streams"). Merge into the adapter's config (Helm chart
# prometheus-community/prometheus-adapter: values `rules.custom`), or apply this ConfigMap when
# the adapter reads its config from it. Prometheus must scrape the pods' :9090/metrics
# (podmonitor.yaml, or the prometheus.io/* annotations of deployment.yaml) with namespace and
# pod labels.
apiVersion: v1
kind: ConfigMap
metadata:
  name: prometheus-adapter-bailando
  namespace: monitoring
data:
  config.yaml: |
    rules:
      - seriesQuery: 'bailando_queued_streams{namespace!="",pod!=""}'
        resources:
          overrides:
            namespace: {resource: "namespace"}
            pod: {resource: "pod"}
        name:
          matches: "^bailando_queued_streams$"
          as: "bailando_queued_streams"
        # A 1 min average per pod: a burst of short waits does not add replicas.
        metricsQuery: 'sum(avg_over_time(<<.Series>>{<<.LabelMatchers>>}[1m])) by (<<.GroupBy>>)'
