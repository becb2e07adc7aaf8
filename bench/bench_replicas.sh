#!/usr/bin/env bash
# Replicas of `ehatune serve` on one PostgreSQL 15 (started here in a temporary directory, as
# `nobody` when run as root), all on this machine's loopback:
#   1. submissions per second with 3 replicas (wrk, POST /v1/jobs on each replica at once);
#   2. claim latency with 3 idle replicas: started_at - created_at of jobs submitted one by one;
#   3. throughput of 60 short jobs (6 particles x 8 iterations of 0.1 s) with 1, 2 and 3 replicas
#      (each --max-running-jobs 1 --threads 1).
#   bench/bench_replicas.sh BUILD_DIR        (BUILD_DIR/cli/ehatune; about a minute)
# The figures depend on the machine and its load: compare them within one run.
set -euo pipefail

build="${1:?usage: bench_replicas.sh BUILD_DIR}"
ehatune="$(cd "$build" && pwd)/cli/ehatune"
pgbin=/usr/lib/postgresql/15/bin
work="$(mktemp -d /tmp/ehatune_bench_replicas_XXXXXX)"
as=""
if [ "$(id -u)" -eq 0 ]; then
  chown nobody "$work"
  as="runuser -u nobody --"
fi
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill "$p" 2> /dev/null || true; done
  wait 2> /dev/null || true
  $as "$pgbin/pg_ctl" -D "$work/data" -m immediate stop > /dev/null 2>&1 || true
  rm -rf "$work"
}
trap cleanup EXIT

port=$(python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
$as "$pgbin/initdb" -D "$work/data" -U ehatune -A trust --no-sync > /dev/null
$as "$pgbin/pg_ctl" -D "$work/data" -l "$work/pg.log" -w \
  -o "-c listen_addresses=127.0.0.1 -p $port -k $work -c max_connections=200" start > /dev/null
psql_db() { psql -X -q -t -A "postgresql://ehatune@127.0.0.1:$port/$1" -c "$2"; }

# start_replicas DB N RUNNING: N replicas on database DB; their ports in $ports.
ports=()
start_replicas() {
  ports=()
  for i in $(seq 1 "$2"); do
    "$ehatune" serve --host 127.0.0.1 --port 0 --db "postgresql://ehatune@127.0.0.1:$port/$1" \
      --replica-id "r$i" --max-running-jobs "$3" --threads 1 --queue-limit 100000 \
      > "$work/r$i.out" 2> "$work/r$i.err" &
    pids+=($!)
  done
  for i in $(seq 1 "$2"); do
    for _ in $(seq 1 100); do
      p=$(sed -n 's/.*listening on http:\/\/[^:]*:\([0-9]*\).*/\1/p' "$work/r$i.out")
      [ -n "$p" ] && break
      sleep 0.1
    done
    ports+=("$p")
  done
}
stop_replicas() {
  for p in "${pids[@]}"; do kill "$p" 2> /dev/null || true; done
  wait 2> /dev/null || true
  pids=()
}

tiny='{"simulation":{"duration":0.02},"tuner":{"particles":2,"iterations":1}}'
short='{"simulation":{"duration":0.1},"tuner":{"particles":6,"iterations":8}}'

# 1. Submissions per second, 3 replicas, 4 connections each, 5 s.
psql_db postgres "CREATE DATABASE submit"
start_replicas submit 3 1
cat > "$work/post.lua" << LUA
wrk.method = "POST"
wrk.body = '$tiny'
wrk.headers["Content-Type"] = "application/json"
LUA
for p in "${ports[@]}"; do
  wrk -t1 -c4 -d5s -s "$work/post.lua" "http://127.0.0.1:$p/v1/jobs" > "$work/wrk.$p" &
done
for p in "${ports[@]}"; do while pgrep -f "wrk.*$p/v1/jobs" > /dev/null; do sleep 0.2; done; done
rate=$(cat "$work"/wrk.* | awk '/Requests\/sec/ {s += $2} END {printf "%.0f", s}')
non2xx=$(cat "$work"/wrk.* | awk '/Non-2xx/ {s += $4} END {print s + 0}')
stored=$(psql_db submit "SELECT count(*) FROM jobs")
stop_replicas
echo "submissions with 3 replicas: $rate per second ($stored jobs stored, $non2xx non-2xx answers)"

# 2. Claim latency: 3 idle replicas, 30 jobs one by one (100 ms apart), round robin.
psql_db postgres "CREATE DATABASE claim"
start_replicas claim 3 1
for i in $(seq 0 29); do
  curl -fsS -o /dev/null -H 'Content-Type: application/json' -d "$tiny" \
    "http://127.0.0.1:${ports[$((i % 3))]}/v1/jobs"
  sleep 0.1
done
sleep 1
latency=$(psql_db claim "SELECT round(percentile_cont(0.5) WITHIN GROUP (ORDER BY d)::numeric, 1) || ' ms median, ' || round(percentile_cont(0.95) WITHIN GROUP (ORDER BY d)::numeric, 1) || ' ms p95' FROM (SELECT (started_at - created_at) / 1e6 AS d FROM jobs WHERE started_at IS NOT NULL) t")
stop_replicas
echo "claim latency (submission to start) with 3 idle replicas: $latency"

# 3. Throughput of 60 short jobs with 1, 2, 3 replicas.
for n in 1 2 3; do
  psql_db postgres "CREATE DATABASE run$n"
  start_replicas "run$n" "$n" 1
  t0=$(date +%s.%N)
  for i in $(seq 0 59); do
    curl -fsS -o /dev/null -H 'Content-Type: application/json' -d "$short" \
      "http://127.0.0.1:${ports[$((i % n))]}/v1/jobs"
  done
  until [ "$(psql_db "run$n" "SELECT count(*) FROM jobs WHERE status = 'succeeded'")" = 60 ]; do
    sleep 0.05
  done
  t1=$(date +%s.%N)
  stop_replicas
  echo "60 short jobs with $n replica(s): $(echo "$t0 $t1" | awk '{printf "%.2f s, %.1f jobs/s", $2 - $1, 60 / ($2 - $1)}')"
done
