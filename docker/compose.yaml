# Scale-out on one host: two bailando-server replicas behind nginx (grpc_pass), which spreads
# gRPC calls over them. Clients connect to the balancer only (localhost:${BAILANDO_LB_PORT}).
#
#   docker compose -f docker/compose.yaml up -d --build          (Docker, from the repo root)
#   podman-compose -f docker/compose.yaml up -d                   (Debian 12's podman-compose 1.0.3;
#                                                                  build the images first, see
#                                                                  docs/deployment.md)
# docker/test.sh brings this file up with podman-compose and checks that streams reach both
# replicas. Environment: BAILANDO_IMAGE, BAILANDO_LB_IMAGE, BASE_IMAGE, BAILANDO_LB_PORT (the
# balancer's host port, or HOST_IP:PORT), BAILANDO_MODELS (a host model repository,
# <name>/<version>/, to mount; see the commented volume below).
# Health: the image's HEALTHCHECK asks /readyz on each replica's metrics port (plain HTTP, also
# when gRPC uses TLS), so `service_healthy` below holds in plaintext and TLS setups alike.
services:
  bailando:
    image: ${BAILANDO_IMAGE:-localhost/bailando:latest}
    build:
      context: ..
      dockerfile: docker/Dockerfile
      args:
        BASE_IMAGE: ${BASE_IMAGE:-debian:bookworm-slim}
    deploy:
      replicas: 2
    environment:
      # Streams in flight at SIGTERM get 25 s to finish, inside the 30 s stop grace period.
      BAILANDO_DRAIN_TIMEOUT: 25s
      BAILANDO_MAX_BATCH: "8"
      BAILANDO_MAX_ACTIVE_STREAMS: "32"
      BAILANDO_MAX_QUEUED_STREAMS: "64"
      # Streams one bearer token may hold (default 32; not applied without tokens, as here).
      # With BAILANDO_AUTH_TOKENS_FILE, set it lower (e.g. 16, half the slots):
      # BAILANDO_MAX_STREAMS_PER_TOKEN: "16"
      # The HTTP/JSON gateway and the web page of each replica (off by default):
      # BAILANDO_HTTP_LISTEN: 0.0.0.0:8080
      # TLS and tokens (mount the files; nginx.conf then needs grpc_pass grpcs://):
      # BAILANDO_TLS_CERT_FILE: /secrets/server.pem
      # BAILANDO_TLS_KEY_FILE: /secrets/server.key
      # BAILANDO_AUTH_TOKENS_FILE: /secrets/tokens.txt
    # A mounted model repository instead of the baked-in demo/1 (versions copied into it later
    # are loaded within BAILANDO_MODEL_POLL_INTERVAL, 10 s; docs/deployment.md):
    # volumes:
    #   - ${BAILANDO_MODELS:-../models}:/opt/bailando/models:ro
    stop_grace_period: 30s
    # The server writes nothing and needs no privilege.
    read_only: true
    cap_drop: ["ALL"]
    security_opt: ["no-new-privileges:true"]
    # gRPC, metrics + probes and the gateway (when on) on the compose network only: clients go
    # through the balancer, and Prometheus scrapes each replica's :9090/metrics by its name.
    expose:
      - "50051"
      - "9090"
      - "8080"

  lb:
    image: ${BAILANDO_LB_IMAGE:-localhost/bailando-lb:latest}
    build:
      context: nginx
      args:
        BASE_IMAGE: ${BASE_IMAGE:-debian:bookworm-slim}
    # nginx resolves the replicas' addresses when it starts, so it starts after them (Docker waits
    # for them to be healthy; podman-compose 1.0.3 only orders the start).
    depends_on:
      bailando:
        condition: service_healthy
    ports:
      - "${BAILANDO_LB_PORT:-50051}:50051"
