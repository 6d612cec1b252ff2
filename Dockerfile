# floc: multi-stage image (built and smoke-tested by scripts/build_container.sh
# with buildah; docker build works the same).
#   builder: Debian 12 with the build packages (scripts/setup.sh --build-only);
#            builds flocd, floc and floc-synth; FLOC_RUN_TESTS=1 also builds
#            and runs the whole test suite, so a broken tree yields no image.
#   runtime: Debian 12 slim with only the shared libraries the binaries load
#            (no OpenCV imgcodecs: floc decodes PNG/JPEG with libpng and
#            libjpeg-turbo itself), numeric non-root user, exec-form
#            entrypoint (SIGTERM reaches flocd and starts its drain) and a
#            gRPC health check.
# Layers go from least to most often changed: packages, then sources
# (.dockerignore keeps docs and Markdown out of the context, so a docs edit
# rebuilds nothing), then binaries, model and config in the runtime.
#
# The bases are pinned: by default the images scripts/build_container.sh
# makes with mmdebstrap from the Debian mirror (tagged with their date);
# from a registry pass a digest, e.g.
#   --build-arg BUILDER_BASE=docker.io/library/debian:12@sha256:<digest>
#   --build-arg RUNTIME_BASE=docker.io/library/debian:12-slim@sha256:<digest>
ARG BUILDER_BASE=localhost/floc-base:debian12
ARG RUNTIME_BASE=localhost/floc-base:debian12-slim

FROM ${BUILDER_BASE} AS builder
ENV DEBIAN_FRONTEND=noninteractive
WORKDIR /src
COPY scripts/setup.sh scripts/setup.sh
RUN bash scripts/setup.sh --build-only && rm -rf /var/lib/apt/lists/*
COPY . .
ARG FLOC_RUN_TESTS=0
RUN cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release \
 && if [ "$FLOC_RUN_TESTS" = 1 ]; then \
      cmake --build build -j"$(nproc)" && ctest --test-dir build --output-on-failure -j2 --timeout 600; \
    else \
      cmake --build build -j"$(nproc)" --target flocd floc floc-synth; \
    fi \
 && mkdir -p /out/bin \
 && cp build/server/flocd build/client/floc build/sim/floc-synth /out/bin/ \
 && strip /out/bin/*

FROM ${RUNTIME_BASE} AS runtime
ENV DEBIAN_FRONTEND=noninteractive
RUN apt-get update \
 && apt-get install -y --no-install-recommends \
      libabsl20220623 libgrpc++1.51 libgrpc29 libprotobuf32 libc-ares2 libre2-9 libssl3 \
      libopencv-core406 libopencv-imgproc406 libopencv-dnn406 libpng16-16 libjpeg62-turbo \
      libpq5 libspdlog1.10 libfmt9 libyaml-cpp0.7 libpoppler-cpp0v5 \
      libprometheus-cpp-core1.0 libprometheus-cpp-pull1.0 libcivetweb1 \
 # libopencv-core406 needs libGLX.so.0, and apt brings libglx0's Mesa vendor
 # with it: the DRI drivers and LLVM (~210 MB). GLX loads a vendor only when
 # a GL context is made, which flocd never does, so they go; the ldd check
 # below fails the build if anything the binaries load went with them.
 && dpkg --purge --force-depends libglx-mesa0 libgl1-mesa-dri libllvm15 libz3-4 libxml2 libicu72 \
 && apt-get clean && rm -rf /var/lib/apt/lists/* /var/cache/apt/* /var/log/* \
 && mkdir -p /var/lib/floc /etc/floc \
 && chown 10001:10001 /var/lib/floc
COPY --from=builder /out/bin/ /usr/local/bin/
RUN if ldd /usr/local/bin/flocd /usr/local/bin/floc /usr/local/bin/floc-synth | grep "not found"; then \
      echo "a shared library the binaries need is missing" >&2; exit 1; fi
# The learned RGB encoders (ONNX + manifest + fixtures): the mono model flocd
# runs by default, and the multi-frame one for `--model_dir
# /usr/share/floc/models/floc-fused-v3`.
COPY models/floc-mono-3d-u24k /usr/share/floc/models/floc-mono-3d-u24k
COPY models/floc-fused-v3 /usr/share/floc/models/floc-fused-v3
COPY deploy/config/flocd.textproto /etc/floc/flocd.textproto
# Numeric: no passwd entry needed, and Kubernetes' runAsNonRoot can verify it.
USER 10001:10001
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
     "--data_dir", "/var/lib/floc", "--model_dir", "/usr/share/floc/models/floc-mono-3d-u24k"]
