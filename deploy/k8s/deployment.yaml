# bailando-server pods. Probes are HTTP GETs on the metrics port (plain HTTP, no token, also when
# gRPC uses TLS): liveness /livez (the process answers; never the model), readiness /readyz (a
# model is loaded and the pod is not draining), a startup probe on /readyz for the first load.
# SIGTERM drains in-flight streams within the grace period; resources follow the memory measured
# by docker/test.sh (docs/deployment.md, "Resources").
apiVersion: apps/v1
kind: Deployment
metadata:
  name: bailando-server
  labels:
    app.kubernetes.io/name: bailando
    app.kubernetes.io/component: server
spec:
  replicas: 2  # the HPA (hpa.yaml) owns this once applied
  selector:
    matchLabels:
      app.kubernetes.io/name: bailando
      app.kubernetes.io/component: server
  strategy:
    type: RollingUpdate
    rollingUpdate:
      maxUnavailable: 0  # a new pod is SERVING before an old one starts draining
      maxSurge: 1
  template:
    metadata:
      labels:
        app.kubernetes.io/name: bailando
        app.kubernetes.io/component: server
      annotations:
        # For Prometheus without the Operator (else podmonitor.yaml).
        prometheus.io/scrape: "true"
        prometheus.io/port: "9090"
        prometheus.io/path: /metrics
    spec:
      # preStop (5 s) + drain (BAILANDO_DRAIN_TIMEOUT, 30 s) + 10 s margin for the final
      # shutdown; the kubelet SIGKILLs at this deadline.
      terminationGracePeriodSeconds: 45
      # The server never talks to the Kubernetes API: no token in the pod for a compromise to use.
      automountServiceAccountToken: false
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001  # the image's user
        runAsGroup: 10001
        fsGroup: 10001
        seccompProfile:
          type: RuntimeDefault
      containers:
        - name: server
          image: bailando  # kustomization.yaml sets the registry and tag
          imagePullPolicy: IfNotPresent
          ports:
            - name: grpc
              containerPort: 50051
            - name: metrics  # /metrics and the probes
              containerPort: 9090
            - name: http  # the HTTP/JSON gateway and the web page (BAILANDO_HTTP_LISTEN)
              containerPort: 8080
          env:
            - name: BAILANDO_DRAIN_TIMEOUT
              value: 30s
            # Two model workers of one thread each on the 2-CPU limit: on 2 cores they hold more
            # streams than one worker of two threads (README, "Real-time capacity"). Set the
            # threads explicitly: LibTorch would start one per node core, not per core of the limit.
            - name: BAILANDO_MODEL_THREADS
              value: "2"
            - name: BAILANDO_INTRA_OP_THREADS
              value: "1"
            - name: OMP_NUM_THREADS
              value: "1"
            - name: BAILANDO_MAX_BATCH
              value: "8"
            # Streams generating at once; beyond, they queue (bailando_queued_streams, the HPA's
            # signal). Set it to the pod's real-time capacity as measured by the load generator
            # (docs/service.md) so that a queue means "add pods": 6 is the full-size model's with
            # the default window, int8 and the two workers above (README, "Real-time capacity";
            # fp32 holds 1, bf16 2, shift 15 more: measure the model and precision you serve).
            - name: BAILANDO_MAX_ACTIVE_STREAMS
              value: "6"
            - name: BAILANDO_MAX_QUEUED_STREAMS
              value: "32"
            # Streams one client holds at most (active + queued; BAILANDO_MAX_STREAMS_PER_TOKEN,
            # default 32; not applied without tokens). With tokens (the Secret below), cap each
            # token at half the slots so that no client can take them all:
            # - name: BAILANDO_MAX_STREAMS_PER_TOKEN
            #   value: "3"
            # The HTTP/JSON gateway and the web page (remove to serve gRPC only).
            - name: BAILANDO_HTTP_LISTEN
              value: 0.0.0.0:8080
            # Input bytes buffered across all calls (768 MiB): with the measured peak below it
            # fits the memory limit (tests/service/server_config_test.cc reads this file).
            - name: BAILANDO_MAX_BUFFERED_BYTES
              value: "805306368"
            # The image serves the model repository /opt/bailando/models (demo/1 inside); mount
            # yours there (the volume below): versions copied into it load within 10 s
            # (BAILANDO_MODEL_POLL_INTERVAL) and take new streams once READY (docs/deployment.md).
          # Loading the full-size model takes 0.33 s (fp32) to 0.47 s (int8) once its file is read
          # (`model_bench --benchmark_filter=ModelLoad`, README "Loading"); allow up to 5 min on a
          # cold node (pulling the image, reading the weights from disk) for the first model to
          # be ready; a pod that never gets one is restarted then.
          startupProbe:
            httpGet:
              path: /readyz
              port: metrics
            periodSeconds: 5
            failureThreshold: 60
          # Out of the endpoints while not ready (loading, draining); /readyz's 503 body says why.
          readinessProbe:
            httpGet:
              path: /readyz
              port: metrics
            periodSeconds: 5
            timeoutSeconds: 3
            failureThreshold: 1
            successThreshold: 1
          # The process answers (its locks are free); draining or a model reload never fails it,
          # so a drain is never cut short by a restart. 4 x 10 s without an answer: restart.
          livenessProbe:
            httpGet:
              path: /livez
              port: metrics
            periodSeconds: 10
            timeoutSeconds: 5
            failureThreshold: 4
          lifecycle:
            preStop:
              # Let endpoint/DNS removal reach clients and proxies before the drain refuses new
              # streams (the image has coreutils' sleep).
              exec:
                command: ["sleep", "5"]
          resources:
            # Measured (docker/test.sh, full-size model, f32 weights): peak RSS 1085 MiB with 8
            # concurrent streams; featurising a 10-minute song adds ~110 MiB; uploads in flight
            # hold their bytes, at most BAILANDO_MAX_BUFFERED_BYTES (768 MiB) together. Request =
            # the measured peak plus a margin; limit = peak + featurisation + the whole budget.
            requests:
              cpu: "2"
              memory: 1536Mi
            limits:
              cpu: "2"
              memory: 2Gi
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true  # the server writes nothing
            capabilities:
              drop: ["ALL"]
          # volumeMounts:
          #   - name: models
          #     mountPath: /opt/bailando/models  # the repository: <name>/<version>/
          #     readOnly: true
      # volumes:
      #   - name: models
      #     persistentVolumeClaim:
      #       claimName: bailando-models  # versions from tools/convert_bailando_checkpoint.py
