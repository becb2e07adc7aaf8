#!/usr/bin/env bash
# The main job: installs what is missing, builds (Release), and runs the paper's experiment on the
# reference rig (ZN tuning, PSO tuning of the SMC's PID surface, Tables I and II).
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"

ehatune_install_missing
ehatune_build -DEHATUNE_BUILD_TESTS=OFF -DEHATUNE_BUILD_BENCHMARKS=OFF
exec "$EHATUNE_BUILD/cli/ehatune" paper "$@"
