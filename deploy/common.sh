# Shared by main.sh and test.sh (and the Dockerfile's build stage): install what is missing,
# configure and build. Sourced, not run.
set -euo pipefail

EHATUNE_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
EHATUNE_BUILD="${EHATUNE_BUILD:-$EHATUNE_ROOT/build}"

# Debian 12 packages the build, the tests and the main job need.
EHATUNE_PACKAGES=(
  build-essential cmake pkg-config curl ca-certificates
  libeigen3-dev libtbb-dev nlohmann-json3-dev libcpp-httplib-dev libsqlite3-dev
  libgtest-dev libgmock-dev libbenchmark-dev libhwy-dev libcli11-dev
  libjs-chart.js libpq-dev libssl-dev libxxhash-dev
)
# What only the tests need besides: systemd-analyze verifies deploy/ehatune.service, script(1)
# gives the CLI tests a pseudo-terminal, python3-jsonschema checks openapi.json's JobSpec against
# the parser, clang-14 and its runtime build the fuzzers' smoke run; chromium and nodejs run the
# dashboard's browser test (tests/browser/; npm too, which test.sh installs when node lacks it).
EHATUNE_TEST_PACKAGES=(systemd bsdutils python3-jsonschema clang-14 libclang-rt-14-dev
  chromium nodejs postgresql-15 iproute2 openssl)
# What the installed `ehatune` needs at run time (the Dockerfile's runtime stage): the shared
# libraries it links, and curl for the container's health check.
EHATUNE_RUNTIME_PACKAGES=(libtbb12 libsqlite3-0 libcpp-httplib0.11 libhwy1 libpq5 libssl3 curl
  ca-certificates)

# _ehatune_apt_install PKG...: installs those of the packages that are missing.
_ehatune_apt_install() {
  local missing=()
  for pkg in "$@"; do
    dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null | grep -q "install ok installed" || missing+=("$pkg")
  done
  [ ${#missing[@]} -eq 0 ] && return 0
  echo "ehatune: installing missing Debian packages: ${missing[*]}" >&2
  local sudo=""
  [ "$(id -u)" -eq 0 ] || sudo="sudo"
  $sudo apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}"
}

# ehatune_install_missing [PKG...]: the build packages (and PKG...) that are missing.
ehatune_install_missing() {
  _ehatune_apt_install "${EHATUNE_PACKAGES[@]}" "$@"
}

# ehatune_install_runtime: the run-time packages only (a slim image).
ehatune_install_runtime() {
  _ehatune_apt_install "${EHATUNE_RUNTIME_PACKAGES[@]}"
}

# ehatune_build [extra cmake args...]: Release build in $EHATUNE_BUILD.
ehatune_build() {
  cmake -S "$EHATUNE_ROOT" -B "$EHATUNE_BUILD" -DCMAKE_BUILD_TYPE=Release "$@"
  cmake --build "$EHATUNE_BUILD" -j "$(nproc)"
}

# ehatune_install_to PREFIX: installs what was built (the `ehatune` executable in PREFIX/bin,
# the client library) under PREFIX.
ehatune_install_to() {
  cmake --install "$EHATUNE_BUILD" --prefix "$1"
}
