# syntax=docker/dockerfile:1
# floc: multi-stage image.
#   builder: Debian 12 with the toolchain; builds everything and runs the
#            whole test suite (ctest), so a broken tree never yields an image.
#   runtime: debian:12-slim with only the shared libraries flocd/floc need,
#            a non-root user, exec-form entrypoint (SIGTERM reaches flocd and
#            triggers its graceful shutdown) and a gRPC health check.
# Build:  docker build -t floc .
# Run:    docker run -p 50051:50051 -p 9464:9464 -v floc-data:/var/lib/floc floc
# (see deploy/docker-compose.yml and docs/service.md)

FROM debian:12 AS builder
ENV DEBIAN_FRONTEND=noninteractive
WORKDIR /src
# Dependencies first, so that source edits reuse this layer.
COPY scripts/setup.sh scripts/setup.sh
RUN scripts/setup.sh && rm -rf /var/lib/apt/lists/*
COPY . .
RUN cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release \
 && cmake --build build -j"$(nproc)" \
 && ctest --test-dir build --output-on-failure -j2 --timeout 300
RUN mkdir -p /out/bin \
 && cp build/server/flocd build/client/floc build/sim/floc-synth /out/bin/ \
 && strip /out/bin/*

FROM debian:12-slim AS runtime
ENV DEBIAN_FRONTEND=noninteractive
RUN apt-get update \
 && apt-get install -y --no-install-recommends \
      libabsl20220623 libgrpc++1.51 libgrpc29 libprotobuf32 libc-ares2 libre2-9 libssl3 \
      libopencv-core406 libopencv-imgproc406 libopencv-imgcodecs406 libopencv-dnn406 \
      libspdlog1.10 libfmt9 libyaml-cpp0.7 \
      libprometheus-cpp-core1.0 libprometheus-cpp-pull1.0 libcivetweb1 \
 && rm -rf /var/lib/apt/lists/* \
 && useradd --system --uid 10001 --home-dir /var/lib/floc --shell /usr/sbin/nologin floc \
 && mkdir -p /var/lib/floc /etc/floc \
 && chown floc:floc /var/lib/floc
COPY --from=builder /out/bin/ /usr/local/bin/
COPY deploy/config/flocd.textproto /etc/floc/flocd.textproto
# The learned RGB encoder (models/floc-mono-v1: ONNX + manifest + fixtures).
COPY models/floc-mono-v1 /usr/share/floc/models/floc-mono-v1
USER floc
WORKDIR /var/lib/floc
VOLUME ["/var/lib/floc"]
EXPOSE 50051 9464
# `floc health` calls grpc.health.v1.Health/Check and exits 0 only when SERVING.
HEALTHCHECK --interval=10s --timeout=5s --start-period=20s --retries=3 \
  CMD ["/usr/local/bin/floc", "--server", "127.0.0.1:50051", "--timeout", "3", "health"]
ENTRYPOINT ["/usr/local/bin/flocd", "--config", "/etc/floc/flocd.textproto"]
# Plaintext inside the container network (publish the port on loopback or put a
# TLS-terminating proxy in front); for TLS on the port itself mount PEM files
# and pass --tls_cert/--tls_key (and --tls_client_ca for mTLS) instead.
CMD ["--listen", "0.0.0.0:50051", "--allow_plaintext", "--metrics", "0.0.0.0:9464", \
     "--data_dir", "/var/lib/floc", "--model_dir", "/usr/share/floc/models/floc-mono-v1"]
