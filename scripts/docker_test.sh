#!/usr/bin/env bash
# make docker-test: build docker/Dockerfile and run the paper scenario in it, one container per
# node (docker/compose.yaml), then check the bag from the host against a host run of the same
# scenario: every published message recorded, the same error to the last digit.
#
# On CI (CI=true) it installs and starts an engine when none runs (Debian's docker.io, dockerd by
# hand: no systemd) and stops the daemon it started. Elsewhere it uses the engine that is there,
# or says in one line what is missing. The base image debian:bookworm-slim is made by debootstrap
# when the tag is missing (no registry needed) and stays in the engine as a cache.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
log() { printf '[docker-test] %s\n' "$*" >&2; }
t0=$(date +%s)
IMAGE=soft_arm:pip
BASE=debian:bookworm-slim
WORK="${SOFT_ARM_DOCKER_WORK:-$ROOT/runs/docker-test}"
rm -rf "$WORK"
started_daemon=""

cleanup() {
  if [ -n "$started_daemon" ]; then
    log "stopping the daemon this script started (pid $started_daemon)"
    kill "$started_daemon" 2>/dev/null || true
    for _ in $(seq 50); do kill -0 "$started_daemon" 2>/dev/null || break; sleep 0.2; done
  fi
}
trap cleanup EXIT

# --- the engine ------------------------------------------------------------------------------
DOCKER=/usr/bin/docker   # Debian's CLI (another one first on PATH may lack the daemon's API)
[ -x "$DOCKER" ] || DOCKER="$(command -v docker || true)"
if [ -z "$DOCKER" ] || ! "$DOCKER" info >/dev/null 2>&1; then
  if [ "${CI:-}" != "true" ]; then
    if [ -z "$DOCKER" ]; then log "no docker CLI: install an engine (e.g. apt-get install docker.io) and start it"; else
      log "no Docker engine answers ($DOCKER info fails): start dockerd (or set CI=true to let this script do it)"; fi
    exit 1
  fi
  if ! command -v dockerd >/dev/null || ! command -v debootstrap >/dev/null || ! command -v docker-compose >/dev/null; then
    log "installing docker.io, docker-compose and debootstrap (apt)"
    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq docker.io docker-compose debootstrap \
      >/dev/null 2>&1 || { log "apt-get install docker.io docker-compose debootstrap failed"; exit 1; }
  fi
  DOCKER=/usr/bin/docker
  mkdir -p "$ROOT/runs"
  dockerd --storage-driver=overlay2 > "$ROOT/runs/dockerd.log" 2>&1 &
  started_daemon=$!
  for _ in $(seq 100); do "$DOCKER" info >/dev/null 2>&1 && break; sleep 0.2; done
  "$DOCKER" info >/dev/null 2>&1 || { log "dockerd did not come up: runs/dockerd.log"; exit 1; }
  log "dockerd started (pid $started_daemon)"
fi
COMPOSE="$(command -v docker-compose || true)"
if [ -z "$COMPOSE" ]; then
  if "$DOCKER" compose version >/dev/null 2>&1; then COMPOSE="$DOCKER compose"; else
    log "no compose: install docker-compose (apt-get install docker-compose) or the compose plugin"; exit 1; fi
fi

# --- the base image --------------------------------------------------------------------------
# The Debian mirror apt uses here (one-line or deb822 sources), "main" or "security".
apt_uri() {
  { cat /etc/apt/sources.list /etc/apt/sources.list.d/*.list 2>/dev/null | awk '/^deb /{for(i=2;i<=NF;i++) if ($i ~ /^http/) print $i}'
    cat /etc/apt/sources.list.d/*.sources 2>/dev/null | awk '/^URIs:/{print $2}'; } \
    | if [ "$1" = security ]; then grep -- -security; else grep -v -- -security; fi | head -1 || true
}
if ! "$DOCKER" image inspect "$BASE" >/dev/null 2>&1; then
  if ! "$DOCKER" pull -q "$BASE" >/dev/null 2>&1; then
    command -v debootstrap >/dev/null || { log "$BASE is missing and cannot be pulled: install debootstrap"; exit 1; }
    mirror="$(apt_uri main)"; security="$(apt_uri security)"
    [ -n "$mirror" ] || mirror=http://deb.debian.org/debian
    [ -n "$security" ] || security=http://deb.debian.org/debian-security
    log "making $BASE with debootstrap from $mirror (no registry; about 50 s)"
    rootfs="$(mktemp -d)"
    debootstrap --variant=minbase --include=ca-certificates bookworm "$rootfs" "$mirror" >/dev/null
    printf 'deb %s bookworm main\ndeb %s bookworm-updates main\ndeb %s bookworm-security main\n' \
      "$mirror" "$mirror" "$security" > "$rootfs/etc/apt/sources.list"
    chroot "$rootfs" apt-get clean
    rm -rf "$rootfs"/var/lib/apt/lists/*
    tar -C "$rootfs" -c . | "$DOCKER" import --change 'CMD ["/bin/bash"]' --change 'ENV LANG=C.UTF-8' - "$BASE" >/dev/null
    rm -rf "$rootfs"
  fi
fi

# --- the image -------------------------------------------------------------------------------
# Extra CA certificates of a re-signing proxy (the host's local ones), for pip inside the build.
find docker/certs -name '*.crt' -delete
cp /usr/local/share/ca-certificates/*.crt docker/certs/ 2>/dev/null || true
log "building $IMAGE from docker/Dockerfile ($(ls docker/certs/*.crt 2>/dev/null | wc -l) extra CA certificate(s))"
mkdir -p "$WORK"
DOCKER_BUILDKIT=0 "$DOCKER" build -f docker/Dockerfile --build-arg BASE="$BASE" -t "$IMAGE" . 2>&1 \
  | tee "$WORK/build.log" | grep --line-buffered -E '^Step [0-9]+/[0-9]+ : ' | cut -c1-100 | sed 's/^/[docker-test]   /' >&2 \
  || true
"$DOCKER" image inspect "$IMAGE" >/dev/null 2>&1 && ! grep -q "^The command .* returned a non-zero code" "$WORK/build.log" \
  || { tail -30 "$WORK/build.log" >&2; log "the image build failed (log: $WORK/build.log)"; exit 1; }
find docker/certs -name '*.crt' -delete

# --- the run: one container per node ---------------------------------------------------------
rm -rf "$WORK/bag" "$WORK/host"
export SOFT_ARM_IMAGE="$IMAGE" SOFT_ARM_RUNS="$WORK"
export ROS_DOMAIN_ID="$(scripts/with_env.sh python -c 'from soft_arm_bringup.domain import empty_domain
with empty_domain() as d: print(d)')"
log "running the graph with compose (ROS_DOMAIN_ID=$ROS_DOMAIN_ID)"
project=(-f docker/compose.yaml -p soft_arm_docker_test)
rc=0
$COMPOSE "${project[@]}" up --no-color --abort-on-container-exit --exit-code-from sim > "$WORK/compose_up.log" 2>&1 || rc=$?
# Every container's whole log (up stops following the others once the simulator exits).
$COMPOSE "${project[@]}" logs --no-color > "$WORK/compose.log" 2>&1 || true
$COMPOSE "${project[@]}" down >/dev/null 2>&1 || true
if [ "$rc" -ne 0 ]; then tail -30 "$WORK/compose.log" >&2; log "the graph in containers failed (exit $rc)"; exit 1; fi

# --- the check, from the host ----------------------------------------------------------------
log "host run of the same scenario, for the reference"
scripts/with_env.sh ros2_ws/install/soft_arm_bringup/lib/soft_arm_bringup/launch_graph paper_damped \
  --out "$WORK/host" > "$WORK/host.log" 2>&1 || { tail -20 "$WORK/host.log" >&2; exit 1; }
scripts/with_env.sh python -m soft_arm_bringup.docker_check "$WORK/bag" "$WORK/compose.log" "$WORK/host"
log "passed in $(( $(date +%s) - t0 )) s"
