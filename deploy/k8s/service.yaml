# Headless Service: DNS returns every ready pod's address (no virtual IP), so gRPC clients can
# balance per call themselves: target dns:///bailando-grpc.<namespace>.svc.cluster.local:50051
# with the round_robin policy. A plain ClusterIP would pin each client's single HTTP/2
# connection, and with it all of its streams, to one pod (docs/deployment.md). Clients that
# cannot do client-side balancing go through an L7 proxy instead: Envoy, or a Linkerd/Istio
# sidecar, which balance gRPC per request over this Service's endpoints.
apiVersion: v1
kind: Service
metadata:
  name: bailando-grpc
  labels:
    app.kubernetes.io/name: bailando
    app.kubernetes.io/component: server
spec:
  clusterIP: None
  selector:
    app.kubernetes.io/name: bailando
    app.kubernetes.io/component: server
  ports:
    - name: grpc
      port: 50051
      targetPort: grpc
      protocol: TCP
      appProtocol: grpc
    - name: http  # the HTTP/JSON gateway and the web page
      port: 8080
      targetPort: http
      protocol: TCP
      appProtocol: http
    - name: metrics
      port: 9090
      targetPort: metrics
      protocol: TCP
      appProtocol: http
