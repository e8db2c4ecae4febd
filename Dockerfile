# syntax=docker/dockerfile:1
# Multi-stage build of the Coax server.
#
# Base images are build arguments so that the image can be built where no registry
# is reachable, from bases made offline (see deploy/README.md):
#   docker build --build-arg BUILDER_IMAGE=rust:1.95-bookworm \
#                --build-arg RUNTIME_IMAGE=debian:bookworm-slim -t coax .
ARG BUILDER_IMAGE=rust:1.95-bookworm
ARG RUNTIME_IMAGE=debian:bookworm-slim

FROM ${BUILDER_IMAGE} AS builder
WORKDIR /src
# Dependency layer: build the dependency graph against stub sources first, so that
# editing src/ does not rebuild every crate. Every workspace member's manifest is
# copied, and deploy/stub-sources.sh gives every target they declare ([[bin]],
# [[bench]], …) a stub file, since Cargo refuses a manifest whose targets are
# missing. The stubs are removed again before the real sources come in.
COPY Cargo.toml Cargo.lock ./
COPY clients/rust/coax-client/Cargo.toml clients/rust/coax-client/Cargo.toml
COPY clients/rust/coax-sim/Cargo.toml clients/rust/coax-sim/Cargo.toml
COPY loadtests/Cargo.toml loadtests/Cargo.toml
COPY deploy/stub-sources.sh /usr/local/bin/stub-sources
RUN stub-sources Cargo.toml clients/rust/coax-client/Cargo.toml clients/rust/coax-sim/Cargo.toml loadtests/Cargo.toml \
        > /tmp/stubs \
 && cargo build --release --locked -p coax --bin coax \
 && xargs rm -f < /tmp/stubs \
 && rm -rf target/release/.fingerprint/coax-* target/release/deps/coax-* target/release/deps/libcoax-*
COPY . .
RUN cargo build --release --locked -p coax --bin coax

FROM ${RUNTIME_IMAGE} AS runtime
RUN useradd --system --uid 10001 --no-create-home coax
COPY --from=builder /src/target/release/coax /usr/local/bin/coax
USER 10001
ENV COAX_BIND=0.0.0.0:8080 \
    COAX_LOG_FORMAT=json
EXPOSE 8080
HEALTHCHECK --interval=10s --timeout=2s --retries=3 \
  CMD ["/usr/local/bin/coax", "healthcheck"]
ENTRYPOINT ["/usr/local/bin/coax"]
