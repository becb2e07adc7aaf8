# Shared by main.sh and test.sh (and the Dockerfile's build stage): install what is missing,
# configure and build. Sourced, not run.
set -euo pipefail

EHATUNE_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
EHATUNE_BUILD="${EHATUNE_BUILD:-$EHATUNE_ROOT/build}"

# Debian 12 packages the build, the tests and the main job need.
EHATUNE_PACKAGES=(
  build-essential cmake pkg-config curl ca-certificates
  libeigen3-dev libtbb-dev nlohmann-json3-dev libcpp-httplib-dev
  libgtest-dev libgmock-dev libbenchmark-dev
)

ehatune_install_missing() {
  local missing=()
  for pkg in "${EHATUNE_PACKAGES[@]}"; do
    dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null | grep -q "install ok installed" || missing+=("$pkg")
  done
  [ ${#missing[@]} -eq 0 ] && return 0
  echo "ehatune: installing missing Debian packages: ${missing[*]}" >&2
  local sudo=""
  [ "$(id -u)" -eq 0 ] || sudo="sudo"
  $sudo apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}"
}

# ehatune_build [extra cmake args...]: Release build in $EHATUNE_BUILD.
ehatune_build() {
  cmake -S "$EHATUNE_ROOT" -B "$EHATUNE_BUILD" -DCMAKE_BUILD_TYPE=Release "$@"
  cmake --build "$EHATUNE_BUILD" -j "$(nproc)"
}
