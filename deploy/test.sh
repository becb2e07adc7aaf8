#!/usr/bin/env bash
# The whole test suite: installs what is missing, builds (Release; warnings are errors under CI),
# runs every test with ctest.
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"

ehatune_install_missing "${EHATUNE_TEST_PACKAGES[@]}"
werror=OFF
[ -n "${CI:-}" ] && werror=ON
ehatune_build -DEHATUNE_BUILD_TESTS=ON -DEHATUNE_WARNINGS_AS_ERRORS="$werror"
cd "$EHATUNE_BUILD"
ctest --output-on-failure -j "$(nproc)" --timeout 900 "$@"
