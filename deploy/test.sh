#!/usr/bin/env bash
# The whole test suite: installs what is missing, builds (Release; warnings are errors under CI),
# runs every test with ctest.
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"

ehatune_install_missing "${EHATUNE_TEST_PACKAGES[@]}"
werror=OFF
[ -n "${CI:-}" ] && werror=ON
ehatune_build -DEHATUNE_BUILD_TESTS=ON -DEHATUNE_WARNINGS_AS_ERRORS="$werror"
# The dashboard's browser test drives Debian's chromium with playwright-core, installed from
# tests/browser/package-lock.json into the build tree (the source tree stays clean). Debian's
# nodejs comes without npm; NodeSource's bundles it.
command -v npm > /dev/null || _ehatune_apt_install npm
(cd "$EHATUNE_BUILD/tests/browser" && npm ci --no-audit --no-fund --loglevel=error)
# The Kubernetes manifests' offline schema check (kubernetes-models), likewise.
(cd "$EHATUNE_BUILD/tests/k8s" && npm ci --no-audit --no-fund --loglevel=error)
cd "$EHATUNE_BUILD"
ctest --output-on-failure -j "$(nproc)" --timeout 900 "$@"

# Tests write only under their own temporary directories, builds only under build*/: inside a git
# checkout, the working tree must be as clean after the suite as a fresh clone.
if git -C "$EHATUNE_ROOT" rev-parse --is-inside-work-tree > /dev/null 2>&1; then
  dirty="$(git -C "$EHATUNE_ROOT" status --porcelain)"
  if [ -n "$dirty" ]; then
    echo "ehatune: the working tree is not clean after the suite (a test or build wrote here):" >&2
    echo "$dirty" >&2
    exit 1
  fi
fi
