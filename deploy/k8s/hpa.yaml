# Scales on the service's queue depth: bailando_queued_streams is the number of streams waiting
# for an active slot (every slot of BAILANDO_MAX_ACTIVE_STREAMS busy). Served to the HPA as a
# Pods metric by prometheus-adapter (rule: prometheus-adapter-rules.yaml). CPU is a poor signal
# here: a pod at its real-time capacity and a pod falling behind both show 100%.
apiVersion: autoscaling/v2
kind: HorizontalPodAutoscaler
metadata:
  name: bailando-server
spec:
  scaleTargetRef:
    apiVersion: apps/v1
    kind: Deployment
    name: bailando-server
  minReplicas: 2
  maxReplicas: 20
  metrics:
    - type: Pods
      pods:
        metric:
          name: bailando_queued_streams
        target:
          # On average less than one waiting stream per pod (averaged over 1 min by the rule).
          type: AverageValue
          averageValue: "1"
  behavior:
    scaleUp:
      stabilizationWindowSeconds: 0
      policies:
        - type: Pods
          value: 4
          periodSeconds: 60
    scaleDown:
      # Streams last minutes and a removed pod drains for up to its grace period: scale down slowly.
      stabilizationWindowSeconds: 600
      policies:
        - type: Pods
          value: 1
          periodSeconds: 120
