# gRPC-aware load balancer for the scale-out setup (docker/compose.yaml): Debian's nginx, whose
# grpc_pass proxies each call (HTTP/2 stream) to an upstream on its own, so the streams of one
# client connection still spread over the replicas.
ARG BASE_IMAGE=debian:bookworm-slim
FROM ${BASE_IMAGE}
ENV DEBIAN_FRONTEND=noninteractive
RUN apt-get update \
 && apt-get install -y --no-install-recommends nginx \
 && rm -rf /var/lib/apt/lists/* /var/cache/apt/* /var/log/apt/* /var/log/dpkg.log \
 && rm -f /etc/nginx/sites-enabled/default
COPY nginx.conf /etc/nginx/nginx.conf
# Runs unprivileged: the config keeps the pid file and temp paths in /tmp and logs to stdio.
USER www-data
EXPOSE 50051/tcp
STOPSIGNAL SIGQUIT
ENTRYPOINT ["nginx", "-g", "daemon off;"]
