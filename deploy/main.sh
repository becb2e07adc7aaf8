#!/usr/bin/env bash
# The main job: installs what is missing, builds (Release), starts the tuning service on its
# embedded default (the SQLite job store, in a scratch directory) on a free loopback port, and
# runs the paper's experiment on the reference rig THROUGH the service with the CLI:
# Ziegler-Nichols, the PSO job followed with a live progress bar, then Tables I and II, and the
# dashboard URL of the PSO job. Stops the service at the end, unless --keep-serving: then the
# service (and its dashboard) stays up until Ctrl-C.
#
# Options are those of `ehatune paper` (--json, --seed S, --no-warm-start, --quiet); --threads N
# sizes the service's worker pool; --keep-serving keeps it running.
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"

ehatune_install_missing
ehatune_build -DEHATUNE_BUILD_TESTS=OFF -DEHATUNE_BUILD_BENCHMARKS=OFF
ehatune="$EHATUNE_BUILD/cli/ehatune"

serve_args=()
paper_args=()
keep_serving=""
while [ $# -gt 0 ]; do
  case "$1" in
    --keep-serving) keep_serving=1; shift ;;
    --threads) serve_args+=(--threads "${2:?--threads needs a value}"); shift 2 ;;
    --threads=*) serve_args+=("$1"); shift ;;
    *) paper_args+=("$1"); shift ;;
  esac
done

run_dir=$(mktemp -d "${TMPDIR:-/tmp}/ehatune_main_XXXXXX")
server_pid=""
stop_server() {
  if [ -n "$server_pid" ] && kill -0 "$server_pid" 2>/dev/null; then
    kill -TERM "$server_pid" 2>/dev/null || true
    wait "$server_pid" 2>/dev/null || true
  fi
  rm -rf "$run_dir"
}
trap stop_server EXIT

# The service on its defaults (the embedded SQLite job store) in a scratch data directory, on
# port 0: it binds a free port and prints it. Its access log (one JSON line per request) goes to
# a file, not to the terminal.
mkdir -p "$run_dir/data"
"$ehatune" serve --host 127.0.0.1 --port 0 --data-dir "$run_dir/data" "${serve_args[@]}" \
  > "$run_dir/serve.out" 2> "$run_dir/access.log" &
server_pid=$!
url=""
for _ in $(seq 100); do
  url=$(grep -o 'http://127\.0\.0\.1:[0-9]*' "$run_dir/serve.out" || true)
  [ -n "$url" ] && break
  kill -0 "$server_pid" 2>/dev/null || break
  sleep 0.1
done
if [ -z "$url" ]; then
  cat "$run_dir/serve.out" "$run_dir/access.log" >&2
  echo "main.sh: ehatune serve did not start" >&2
  exit 3
fi
ready=""
for _ in $(seq 100); do
  if curl -sf "$url/readyz" > /dev/null; then ready=1; break; fi
  sleep 0.1
done
[ -n "$ready" ] || { echo "main.sh: $url/readyz never answered" >&2; exit 3; }
echo "ehatune serve: $url (job store in $run_dir/data, removed at the end)" >&2

rc=0
"$ehatune" paper --url "$url" "${paper_args[@]}" || rc=$?

# The paper's PSO job is the newest job on this fresh service; its page on the dashboard.
job=$(curl -sf "$url/v1/jobs?limit=1" | grep -o '"id":"job-[0-9]*"' | head -n 1 | cut -d'"' -f4 || true)
if [ -n "$job" ]; then
  dashboard="$url/#/jobs/$job"
  echo "Dashboard of the paper's PSO job: $dashboard" >&2
else
  dashboard="$url/"
  echo "Dashboard: $dashboard" >&2
fi
if [ -n "$keep_serving" ]; then
  echo "ehatune serve keeps serving on $url (--keep-serving); Ctrl-C stops it" >&2
  trap 'stop_server; exit "$rc"' INT TERM
  wait "$server_pid" || true
  server_pid=""
else
  echo "(the service stops now; ./deploy/main.sh --keep-serving keeps it up)" >&2
fi
exit "$rc"
