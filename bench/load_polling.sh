#!/usr/bin/env bash
# bench/load_polling.sh [BUILD_DIR] — the HTTP front under polling load (issue 9).
#
# Starts `ehatune serve` on the file store (a SQLite database in a scratch directory, a
# checkpoint after every iteration), submits two paper jobs (the default spec: the paper's PSO
# scenario, 1000 iterations), and once both run, drives 64 keep-alive connections (wrk, 2 threads) polling
# GET /v1/jobs/{id} for DURATION seconds, then GET /v1/jobs/{id}/history?since=N. Prints p50, p99
# and requests/s of each, and whether the jobs kept running meanwhile. Goals on 2 cores: p99 at
# most 5 ms and at least 5,000 requests/s. Exits 1 when a request failed (a non-2xx answer or a
# socket error), when the jobs did not run, or when a figure could not be read; the figures are
# printed either way, with the load average (other work on the machine shows in them).
#
# Needs wrk (Debian: `apt-get install wrk`), curl and python3. Environment: DURATION (10),
# CONNECTIONS (64), SERVE_FLAGS (extra `ehatune serve` flags, e.g. "--worker-nice idle"). Not part
# of the test suite: its figures depend on the machine.
set -euo pipefail

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${1:-${EHATUNE_BUILD:-$root/build}}"
bin="$build/cli/ehatune"
duration="${DURATION:-10}"
connections="${CONNECTIONS:-64}"
for tool in wrk curl python3; do
  command -v "$tool" > /dev/null || { echo "load_polling.sh: needs $tool (apt-get install $tool)" >&2; exit 2; }
done
[ -x "$bin" ] || { echo "load_polling.sh: no $bin (build the ehatune target first)" >&2; exit 2; }

dir="$(mktemp -d)"
pid=""
cleanup() {
  if [ -n "$pid" ] && kill -0 "$pid" 2> /dev/null; then
    kill -TERM "$pid" 2> /dev/null || true
    wait "$pid" 2> /dev/null || true
  fi
  rm -rf "$dir"
}
trap cleanup EXIT

# shellcheck disable=SC2086 # SERVE_FLAGS is a list of flags
"$bin" serve --host 127.0.0.1 --port 0 --db "$dir/ehatune.db" --checkpoint-every 1 ${SERVE_FLAGS:-} \
  > "$dir/serve.out" 2> "$dir/serve.log" &
pid=$!
port=""
for _ in $(seq 1 200); do
  port="$(sed -n 's|.*listening on http://127.0.0.1:\([0-9]*\).*|\1|p' "$dir/serve.out")"
  [ -n "$port" ] && break
  sleep 0.05
done
[ -n "$port" ] || { echo "load_polling.sh: the service did not start" >&2; cat "$dir/serve.out" >&2; exit 1; }
base="http://127.0.0.1:$port"

json_field() {  # json_field FIELD < document
  python3 -c 'import json, sys; d = json.load(sys.stdin); print(eval("d" + sys.argv[1]))' "$1"
}

# The paper's PSO job with a budget of 1000 iterations instead of 100, so that both are still
# running when the load ends.
"$bin" spec | python3 -c 'import json, sys; d = json.load(sys.stdin); d["tuner"]["iterations"] = 1000; print(json.dumps(d))' > "$dir/paper.json"
ids=()
for n in 1 2; do
  ids+=("$(curl -sf -X POST -H 'Content-Type: application/json' --data-binary "@$dir/paper.json" \
    "$base/v1/jobs" | json_field '["id"]')")
done
# Both running, with a few iterations recorded (history?since=N then has news to send).
for _ in $(seq 1 600); do
  ready=0
  for id in "${ids[@]}"; do
    doc="$(curl -sf "$base/v1/jobs/$id")"
    status="$(json_field '["status"]' <<< "$doc")"
    iteration="$(json_field '["progress"]["iteration"]' <<< "$doc")"
    [ "$status" = running ] && [ "$iteration" -ge 3 ] && ready=$((ready + 1))
  done
  [ "$ready" -eq 2 ] && break
  sleep 0.1
done
[ "$ready" -eq 2 ] || { echo "load_polling.sh: the jobs did not start" >&2; exit 1; }
id="${ids[0]}"

# wrk's latency distribution in milliseconds: "50%  304.00us" -> 0.304
percentile() {  # percentile 50|99 < wrk output
  awk -v p="$1%" '$1 == p {
    v = $2; u = v; sub(/[0-9.]+/, "", u); sub(/[a-z]+$/, "", v);
    if (u == "us") v /= 1000; else if (u == "s") v *= 1000; else if (u == "m") v *= 60000;
    printf "%.3f", v }'
}

failed=0
run() {  # run LABEL PATH
  local out
  if ! out="$(wrk -t2 -c"$connections" -d"${duration}s" --latency "$base$2")"; then
    echo "load_polling.sh: wrk failed on $2" >&2
    failed=1
    return
  fi
  local p50 p99 rps errors
  p50="$(percentile 50 <<< "$out")"
  p99="$(percentile 99 <<< "$out")"
  rps="$(awk '$1 == "Requests/sec:" { printf "%.0f", $2 }' <<< "$out")"
  errors="$(awk '/Non-2xx|Socket errors/' <<< "$out")"
  printf '%-34s p50 %7s ms   p99 %7s ms   %8s requests/s\n' "$1" "${p50:-?}" "${p99:-?}" "${rps:-?}"
  if [ -n "$errors" ]; then
    echo "  FAILED: $errors" >&2
    failed=1
  fi
  if [ -z "$p50" ] || [ -z "$p99" ] || [ -z "$rps" ]; then
    echo "  FAILED: could not read the figures of wrk's output:" >&2
    echo "$out" >&2
    failed=1
  fi
}

echo "ehatune serve on the file store (checkpoint every iteration), two paper jobs running;"
echo "wrk: 2 threads, $connections keep-alive connections, ${duration} s each, $(nproc) cores;"
echo "load average before: $(cut -d' ' -f1-3 /proc/loadavg)${SERVE_FLAGS:+; serve flags: $SERVE_FLAGS}"
before="$(curl -sf "$base/v1/jobs/$id" | json_field '["progress"]["iteration"]')"
run "GET /v1/jobs/{id}" "/v1/jobs/$id"
# A poller asks for what came since it last looked: N is a few iterations back when it starts.
since="$(curl -sf "$base/v1/jobs/$id" | json_field '["progress"]["iteration"]')"
since=$((since - 2))
run "GET /v1/jobs/{id}/history?since=N" "/v1/jobs/$id/history?since=$since"
entries="$(curl -sf "$base/v1/jobs/$id/history?since=$since" | json_field '["history"].__len__()')"
for j in "${ids[@]}"; do
  doc="$(curl -sf "$base/v1/jobs/$j")"
  status="$(json_field '["status"]' <<< "$doc")"
  echo "$j: $status, iteration $(json_field '["progress"]["iteration"]' <<< "$doc") of $(json_field '["progress"]["iterations"]' <<< "$doc")"
  if [ "$status" != running ]; then
    echo "  FAILED: $j is no longer running (its figures are not under load)" >&2
    failed=1
  fi
done
echo "(the first job was at iteration $before when the load started, N = $since, $entries entries"
echo " after N at the end; load average $(cut -d' ' -f1-3 /proc/loadavg))"
exit "$failed"
