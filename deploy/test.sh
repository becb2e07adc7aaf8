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

# Fuzz smoke: the libFuzzer targets built with clang (ASan, UBSan) in a build directory of their
# own, each run for EHATUNE_FUZZ_SECONDS (30; 0 skips) from its committed corpus; new inputs and
# crash files stay in that build directory.
fuzz_seconds="${EHATUNE_FUZZ_SECONDS:-30}"
if [ "$fuzz_seconds" != 0 ]; then
  fuzz_build="${EHATUNE_FUZZ_BUILD:-$EHATUNE_ROOT/build-fuzz}"
  fuzz_targets=(fuzz_job_spec fuzz_swarm_state fuzz_http_request)
  launcher=()
  command -v ccache > /dev/null && launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache
                                             -DCMAKE_C_COMPILER_LAUNCHER=ccache)
  cmake -S "$EHATUNE_ROOT" -B "$fuzz_build" -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DCMAKE_C_COMPILER=clang-14 -DCMAKE_CXX_COMPILER=clang++-14 -DEHATUNE_BUILD_FUZZERS=ON \
    -DEHATUNE_BUILD_TESTS=OFF -DEHATUNE_BUILD_BENCHMARKS=OFF "${launcher[@]}" > /dev/null
  cmake --build "$fuzz_build" --target "${fuzz_targets[@]}" -j "$(nproc)"
  # The three run side by side (each is one thread), each into a log of its own: the smoke takes
  # EHATUNE_FUZZ_SECONDS of wall time, not three times that.
  pids=()
  for target in "${fuzz_targets[@]}"; do
    mkdir -p "$fuzz_build/corpus-$target"
    "$fuzz_build/fuzz/$target" -max_total_time="$fuzz_seconds" -rss_limit_mb=2048 -timeout=10 \
      -print_final_stats=1 -artifact_prefix="$fuzz_build/$target-" \
      "$fuzz_build/corpus-$target" "$EHATUNE_ROOT/fuzz/corpus/$target" \
      > "$fuzz_build/$target.log" 2>&1 &
    pids+=($!)
  done
  fuzz_failed=0
  for i in "${!fuzz_targets[@]}"; do
    target="${fuzz_targets[$i]}"
    if wait "${pids[$i]}"; then
      echo "ehatune: $target: no crash in ${fuzz_seconds} s ($(grep -o 'stat::number_of_executed_units: *[0-9]*' "$fuzz_build/$target.log" | grep -o '[0-9]*$') runs)"
    else
      echo "ehatune: $target failed; its log ($fuzz_build/$target.log):" >&2
      cat "$fuzz_build/$target.log" >&2
      fuzz_failed=1
    fi
  done
  [ "$fuzz_failed" -eq 0 ] || exit 1
fi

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
