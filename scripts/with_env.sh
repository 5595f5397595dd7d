#!/usr/bin/env bash
# Run one command inside the soft_arm environment: scripts/with_env.sh python -m pytest tests
set -eo pipefail
# shellcheck disable=SC1091
source "$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)/env.sh"
exec "$@"
