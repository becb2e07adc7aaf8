#!/usr/bin/env bash
# A release build of the `ehatune` executable installed under PREFIX (default /usr/local):
# installs the Debian packages it needs when they are missing, builds in build/ (no tests, no
# benchmarks), installs. The Dockerfile's build stage runs exactly this; so does a bare-metal
# install (README, systemd).
#   ./deploy/build.sh [PREFIX]
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"

prefix="${1:-/usr/local}"
ehatune_install_missing
ehatune_build -DEHATUNE_BUILD_TESTS=OFF -DEHATUNE_BUILD_BENCHMARKS=OFF
ehatune_install_to "$prefix"
