#!/usr/bin/env bash
# The installed package end to end, as a lab would use it: `cmake --install` the build tree into
# a temporary prefix, build client/examples/lab_tool against that prefix (find_package(ehatune),
# ehatune::client), start the installed `ehatune serve` on a free loopback port, run the lab tool
# against it and check that it tuned a job; then stop the server. Every step is time-bounded.
# The package is the client without the engine: its CMake config names no Eigen, oneTBB,
# Highway or engine target, its headers include none of them, and the lab tool's compilation
# reads no header of theirs (its compiler dependency file).
#
#   installed_client_example.sh BUILD_DIR SOURCE_DIR CMAKE CXX_COMPILER
set -euo pipefail
build=$1 source=$2 cmake=$3 cxx=$4

work=$(mktemp -d "${TMPDIR:-/tmp}/ehatune_installed_XXXXXX")
server_pid=""
cleanup() {
  if [ -n "$server_pid" ] && kill -0 "$server_pid" 2>/dev/null; then
    kill -TERM "$server_pid" 2>/dev/null || true
    wait "$server_pid" 2>/dev/null || true
  fi
  rm -rf "$work"
}
trap cleanup EXIT
fail() { echo "installed_client_example: $*" >&2; exit 1; }

prefix=$work/prefix
echo "== cmake --install $build --prefix $prefix"
timeout 120 "$cmake" --install "$build" --prefix "$prefix" > "$work/install.log" ||
  { cat "$work/install.log"; fail "install failed"; }
config=$(find "$prefix" -name ehatuneConfig.cmake | head -n 1)
[ -n "$config" ] || fail "no ehatuneConfig.cmake under $prefix"
[ -x "$prefix/bin/ehatune" ] || fail "no bin/ehatune under $prefix"
[ -f "$prefix/include/ehatune/client/client.hpp" ] || fail "no client headers under $prefix"
[ -f "$prefix/include/ehatune/client/ehatune_client.h" ] || fail "no C header under $prefix"
# Shell completion where bash-completion and zsh look for it, and valid bash.
[ -f "$prefix/share/bash-completion/completions/ehatune" ] || fail "no bash completion under $prefix"
[ -f "$prefix/share/zsh/site-functions/_ehatune" ] || fail "no zsh completion under $prefix"
bash -n "$prefix/share/bash-completion/completions/ehatune" || fail "the bash completion is not bash"
# The build's warning flags stay in the build tree.
if grep -rq -- "-Werror\|-Wold-style-cast" "$(dirname "$config")"; then
  fail "the installed package imposes the build's warning flags"
fi
# No engine in the package: neither its dependencies nor its targets.
engine='Eigen3?|TBB|tbb|hwy|Highway|ehatune::(core|wire|server|cli)([^_[:alnum:]]|$)|ehatune_(core|wire|server|cli)([^_[:alnum:]]|$)'
if grep -rEn "$engine" "$(dirname "$config")"; then
  fail "the exported CMake config names the engine or its dependencies (above)"
fi
grep -q 'ehatune::client' "$(dirname "$config")"/ehatuneTargets.cmake ||
  fail "the exported targets have no ehatune::client"
grep -q 'ehatune::wire_documents' "$(dirname "$config")"/ehatuneTargets.cmake ||
  fail "the exported targets have no ehatune::wire_documents"
[ ! -e "$prefix/include/ehatune/core" ] || fail "the engine's headers are installed"
[ -f "$prefix/include/ehatune/wire/documents.hpp" ] || fail "no document headers under $prefix"
if grep -rEn '#include [<"](Eigen|tbb/|oneapi/|hwy/|ehatune/core/)' "$prefix/include"; then
  fail "an installed header includes the engine or its dependencies (above)"
fi

echo "== build the lab tool against the installed package"
timeout 300 "$cmake" -S "$source/client/examples/lab_tool" -B "$work/lab" \
  -DCMAKE_PREFIX_PATH="$prefix" -DCMAKE_BUILD_TYPE=Release -DCMAKE_CXX_COMPILER="$cxx" \
  > "$work/lab-configure.log" || { cat "$work/lab-configure.log"; fail "configure failed"; }
timeout 300 "$cmake" --build "$work/lab" > "$work/lab-build.log" 2>&1 ||
  { cat "$work/lab-build.log"; fail "build failed"; }
# Every header the compiler read for the lab tool (its dependency file): none of the engine's.
depfile=$(find "$work/lab" -name 'main.cpp.o.d' | head -n 1)
[ -n "$depfile" ] || fail "no compiler dependency file for the lab tool"
grep -q 'ehatune/client/client.hpp' "$depfile" || fail "the dependency file misses client.hpp"
if grep -En 'eigen3|/tbb/|/oneapi/|/hwy/|ehatune/core/' "$depfile"; then
  fail "the lab tool's compilation read the engine's headers (above)"
fi
if grep -rEn 'eigen3|tbb|hwy' "$work/lab/CMakeFiles/lab_tool.dir/flags.make"; then
  fail "the lab tool compiles with the engine's include paths (above)"
fi

echo "== start the installed ehatune serve on a free port"
mkdir -p "$work/data"
"$prefix/bin/ehatune" serve --host 127.0.0.1 --port 0 --threads 2 --data-dir "$work/data" \
  > "$work/serve.out" 2> "$work/serve.log" &
server_pid=$!
url=""
for _ in $(seq 100); do
  url=$(grep -o 'http://127\.0\.0\.1:[0-9]*' "$work/serve.out" || true)
  [ -n "$url" ] && break
  kill -0 "$server_pid" 2>/dev/null || break
  sleep 0.1
done
[ -n "$url" ] || { cat "$work/serve.out" "$work/serve.log"; fail "the server did not start"; }
echo "   $url"

echo "== run the lab tool"
timeout 120 "$work/lab/lab_tool" "$url" | tee "$work/lab.out"
grep -q '^submitted job-1 to ' "$work/lab.out" || fail "no submission line"
grep -q '^iteration 10/10  gbest ' "$work/lab.out" || fail "no progress up to iteration 10"
grep -Eq '^gains: kp [0-9.]+  ki [0-9.e+]+  kd [0-9.]+$' "$work/lab.out" || fail "no gains"

echo "== the installed CLI sees the job"
timeout 60 "$prefix/bin/ehatune" status job-1 --url "$url" --output json > "$work/status.json"
grep -q '"status": "succeeded"' "$work/status.json" || fail "job-1 did not succeed"
grep -q '"name": "lab tool"' "$work/status.json" || fail "job-1 is not the lab tool's"

kill -TERM "$server_pid"
timeout 30 tail --pid="$server_pid" -f /dev/null || fail "the server did not stop on SIGTERM"
wait "$server_pid" || fail "the server exited with an error"
server_pid=""
echo "== ok"
