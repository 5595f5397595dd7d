# soft_arm on plain Debian with the pip wheels: the README's own set-up (scripts/setup.sh) in an
# image. CI builds it and runs the graph in it (make docker-test, scripts/docker_test.sh).
#   DOCKER_BUILDKIT=0 docker build -f docker/Dockerfile -t soft_arm:pip .
# BASE: any Debian/Ubuntu image with Python 3.11 or 3.12 (default debian:bookworm-slim; on a
# machine without a registry, scripts/docker_test.sh makes that tag with debootstrap).
# Behind a proxy that re-signs HTTPS (corporate networks, these CI machines): put its CA
# certificates (*.crt) into docker/certs/ before building; they are trusted in the image and never
# committed (docker/certs/.gitignore).
ARG BASE=debian:bookworm-slim
FROM ${BASE}

SHELL ["/bin/bash", "-o", "pipefail", "-c"]
ENV LANG=C.UTF-8 DEBIAN_FRONTEND=noninteractive
RUN apt-get update && apt-get install -y --no-install-recommends \
      python3 python3-venv python3-dev cmake make gcc g++ ca-certificates procps \
    && rm -rf /var/lib/apt/lists/*
COPY docker/certs/ /usr/local/share/ca-certificates/soft_arm/
RUN update-ca-certificates >/dev/null
ENV PIP_CERT=/etc/ssl/certs/ca-certificates.crt REQUESTS_CA_BUNDLE=/etc/ssl/certs/ca-certificates.crt

WORKDIR /soft_arm
# The set-up's inputs first (the venv layer is rebuilt only when the pins change), then the sources.
COPY requirements requirements
COPY scripts scripts
COPY Makefile ./
COPY ros2_ws/src ros2_ws/src
RUN bash scripts/setup.sh && rm -rf /root/.cache/pip ros2_ws/log

# The graph's parameter file, made from a scenario exactly as the launcher makes it.
ARG SCENARIO=paper_damped
RUN mkdir -p /soft_arm/params && scripts/with_env.sh python -m soft_arm_bringup.graph params \
      ros2_ws/src/soft_arm_bringup/config/${SCENARIO}.yaml --record > /soft_arm/params/graph_params.yaml

# Every command runs in the set-up's environment; nodes as install/<pkg>/lib/<pkg>/<exe>.
ENTRYPOINT ["/soft_arm/scripts/with_env.sh"]
CMD ["bash"]
