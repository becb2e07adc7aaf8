// The PostgreSQL JobStore (postgres_job_store.hpp) with the shared queue and the leases of
// job_leases.hpp. A pool of connections serves every call (reads never wait for another call's
// commit); a listener thread on a connection of its own receives NOTIFY ehatune_jobs. Times are
// nanoseconds since the Unix epoch in BIGINT columns (exact for std::chrono::system_clock), lease
// times are the database's clock (clock_timestamp()), so the replicas' clocks need not agree.

#include "ehatune/server/postgres_job_store.hpp"

#include <poll.h>
#include <sys/eventfd.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <mutex>
#include <stdexcept>
#include <thread>

#include "ehatune/server/config.hpp"
#include "ehatune/wire/swarm_state_json.hpp"
#include "postgres_connection.hpp"
#include "store_columns.hpp"

namespace ehatune::server {

namespace {

namespace pg = detail::pg;
using nlohmann::json;
using pg::param;
using SteadyClock = std::chrono::steady_clock;

constexpr int kSchemaVersion = 1;
/// pg_advisory_xact_lock key of the migrations ("ehatune" in ASCII).
constexpr std::int64_t kMigrationLock = 0x0065686174756e65;
constexpr const char* kChannel = "ehatune_jobs";

constexpr std::string_view kSchema1 = R"sql(
CREATE TABLE jobs (
  sequence         BIGSERIAL PRIMARY KEY,
  name             TEXT NOT NULL,
  status           TEXT NOT NULL
                   CHECK (status IN ('queued', 'running', 'succeeded', 'failed', 'cancelled')),
  spec             TEXT NOT NULL,
  fingerprint      TEXT NOT NULL,
  idempotency_key  TEXT UNIQUE,
  iteration        BIGINT NOT NULL DEFAULT 0,
  iterations       BIGINT NOT NULL,
  evaluations      BIGINT NOT NULL DEFAULT 0,
  best_cost        DOUBLE PRECISION,
  best_status      TEXT,
  best_gains       TEXT,
  created_at       BIGINT NOT NULL,
  started_at       BIGINT,
  finished_at      BIGINT,
  error_code       TEXT,
  error_message    TEXT,
  stop_reason      TEXT,
  cancel_requested BOOLEAN NOT NULL DEFAULT false,
  run_seconds      DOUBLE PRECISION NOT NULL DEFAULT 0,
  -- The lease: who runs the job, which claim of it this is, until when (database clock).
  lease_owner      TEXT,
  lease_generation BIGINT NOT NULL DEFAULT 0,
  lease_expires_at TIMESTAMPTZ
);
CREATE INDEX jobs_by_status ON jobs (status, sequence);
CREATE INDEX jobs_unfinished ON jobs (sequence) WHERE status IN ('queued', 'running');
CREATE INDEX jobs_by_finished_at ON jobs (finished_at) WHERE finished_at IS NOT NULL;
CREATE TABLE history (
  job       BIGINT NOT NULL REFERENCES jobs (sequence) ON DELETE CASCADE,
  iteration BIGINT NOT NULL,
  entry     TEXT NOT NULL,
  PRIMARY KEY (job, iteration)
);
CREATE TABLE checkpoints (
  job         BIGINT PRIMARY KEY REFERENCES jobs (sequence) ON DELETE CASCADE,
  iteration   BIGINT NOT NULL,
  evaluations BIGINT NOT NULL,
  swarm       TEXT NOT NULL,
  best_cost   DOUBLE PRECISION,
  best_status TEXT,
  best_gains  TEXT,
  written_at  BIGINT NOT NULL,
  run_seconds DOUBLE PRECISION NOT NULL DEFAULT 0
);
CREATE TABLE results (
  job      BIGINT PRIMARY KEY REFERENCES jobs (sequence) ON DELETE CASCADE,
  document TEXT NOT NULL
);
CREATE TABLE replicas (
  id         TEXT PRIMARY KEY,
  started_at TIMESTAMPTZ NOT NULL,
  seen_at    TIMESTAMPTZ NOT NULL
);
)sql";

struct Migration {
  int version;
  std::string_view description;
  std::string_view sql;
};

const std::vector<Migration>& migrations() {
  static const std::vector<Migration> m{
      {1, "jobs, history, checkpoints, results, leases, replicas", kSchema1}};
  return m;
}

using detail::dump;
using detail::from_ns;
using detail::kSummaryColumns;
using detail::sequence_of;
using detail::to_int;
using detail::to_ns;
using detail::to_size;

JobSummary read_summary(const pg::Result& r, int row) {
  JobSummary j;
  j.sequence = static_cast<std::uint64_t>(r.integer(row, 0));
  j.id = job_id(j.sequence);
  j.name = r.text(row, 1);
  const std::string status = r.text(row, 2);
  const auto parsed = job_status_from_string(status);
  if (!parsed) throw std::runtime_error("job store: unknown status \"" + status + "\"");
  j.status = *parsed;
  j.spec = json::parse(r.text(row, 3));
  j.fingerprint = r.text(row, 4);
  j.idempotency_key = r.optional_text(row, 5).value_or("");
  j.progress.iteration = to_size(r.integer(row, 6));
  j.progress.iterations = to_size(r.integer(row, 7));
  j.progress.evaluations = to_size(r.integer(row, 8));
  if (!r.is_null(row, 11)) {
    j.best = JobBest{r.is_null(row, 9) ? std::nan("") : r.real(row, 9), r.text(row, 10),
                     json::parse(r.text(row, 11))};
  }
  j.created_at = from_ns(r.integer(row, 12));
  if (const auto t = r.optional_integer(row, 13)) j.started_at = from_ns(*t);
  if (const auto t = r.optional_integer(row, 14)) j.finished_at = from_ns(*t);
  if (const auto code = r.optional_text(row, 15)) j.error = JobError{*code, r.text(row, 16)};
  j.stop_reason = r.optional_text(row, 17);
  j.cancel_requested = r.boolean(row, 18);
  j.has_result = r.boolean(row, 19);
  j.run_seconds = r.real(row, 20);
  return j;
}

void push_best(std::vector<pg::Param>& p, const std::optional<JobBest>& best) {
  if (best) {
    p.push_back(param(best->cost));
    p.push_back(param(std::string_view(best->status)));
    p.push_back(param(std::string_view(dump(best->gains))));
  } else {
    p.insert(p.end(), 3, std::nullopt);
  }
}

std::string default_replica_id() {
  char host[256] = {};
  if (::gethostname(host, sizeof host - 1) != 0) host[0] = '\0';
  return std::string(host[0] ? host : "replica") + "-" + std::to_string(::getpid());
}

void notify(pg::Connection& c, char kind, std::int64_t seq) {
  (void)c.exec("SELECT pg_notify($1, $2)",
               {param(kChannel), param(std::string(1, kind) + ":" + std::to_string(seq))});
}

class PostgresJobStore final : public SharedJobStore {
 public:
  explicit PostgresJobStore(const PostgresStoreOptions& options)
      : options_(options),
        replica_(options.replica_id.empty() ? default_replica_id() : options.replica_id),
        pool_(connect_options(options, replica_), options.connections) {
    validate(options_);
    {
      auto c = pool_.acquire();
      migrate(*c);
    }
    probe_write();  // registers the replica
    if (options_.retention.count() > 0) sweep();
    wake_fd_ = ::eventfd(0, EFD_CLOEXEC | EFD_NONBLOCK);
    listener_ = std::thread([this] { listen_loop(); });
  }

  ~PostgresJobStore() override {
    {
      const std::lock_guard lock(listener_mutex_);
      stopping_ = true;
    }
    if (wake_fd_ >= 0) {
      const std::uint64_t one = 1;
      [[maybe_unused]] const ssize_t n = ::write(wake_fd_, &one, sizeof one);
    }
    if (listener_.joinable()) listener_.join();
    if (wake_fd_ >= 0) ::close(wake_fd_);
  }

  PostgresJobStore(const PostgresJobStore&) = delete;
  PostgresJobStore& operator=(const PostgresJobStore&) = delete;

  // --- JobStore writes -------------------------------------------------------------------------

  JobSummary insert(const NewJob& job) override {
    auto c = pool_.acquire();
    pg::Transaction tx(*c);
    const pg::Result r = c->exec(
        "INSERT INTO jobs (name, status, spec, fingerprint, idempotency_key, iterations, "
        "created_at) VALUES ($1, 'queued', $2, $3, $4, $5, $6) "
        "ON CONFLICT (idempotency_key) DO NOTHING RETURNING sequence",
        {param(std::string_view(job.name)), param(std::string_view(dump(job.spec))),
         param(std::string_view(job.fingerprint)), pg::optional_param(job.idempotency_key),
         param(to_int(job.iterations)), param(to_ns(job.created_at))});
    if (r.rows() == 0) {
      // Another replica stored this key first (after our caller looked it up).
      tx.commit();
      const pg::Result e = c->exec(
          "SELECT " + std::string(kSummaryColumns) + " FROM jobs WHERE idempotency_key = $1",
          {param(std::string_view(job.idempotency_key))});
      if (e.rows() == 0) throw StoreError(StoreError::Kind::busy, "idempotency key in flux");
      throw IdempotencyKeyTaken(read_summary(e, 0));
    }
    const std::int64_t seq = r.integer(0, 0);
    notify(*c, 'q', seq);
    tx.commit();
    JobSummary s;
    s.sequence = static_cast<std::uint64_t>(seq);
    s.id = job_id(s.sequence);
    s.name = job.name;
    s.spec = job.spec;
    s.progress.iterations = job.iterations;
    s.created_at = job.created_at;
    s.idempotency_key = job.idempotency_key;
    s.fingerprint = job.fingerprint;
    return s;
  }

  void mark_running(std::string_view id, TimePoint started_at) override {
    const std::int64_t seq = sequence_of(id);
    auto c = pool_.acquire();
    pg::Transaction tx(*c);
    std::vector<pg::Param> p{param(to_ns(started_at)), param(seq)};
    const std::string where = fence(seq, p);
    const pg::Result r = c->exec(
        "UPDATE jobs SET status = 'running', started_at = coalesce(started_at, $1) "
        "WHERE sequence = $2" +
            where,
        p);
    if (r.affected() == 0) lost(*c, seq, id);
    const pg::Result k = c->exec("SELECT iteration FROM checkpoints WHERE job = $1", {param(seq)});
    notify(*c, 'p', seq);
    tx.commit();
    const std::lock_guard lock(mutex_);
    cadence_[seq] = Cadence{k.rows() ? to_size(k.integer(0, 0)) : 0, SteadyClock::now()};
  }

  void mark_cancel_requested(std::string_view id) override {
    const std::int64_t seq = sequence_of(id);
    auto c = pool_.acquire();
    pg::Transaction tx(*c);
    const pg::Result r =
        c->exec("UPDATE jobs SET cancel_requested = true WHERE sequence = $1", {param(seq)});
    if (r.affected() == 0) throw std::logic_error("job store: no job " + std::string(id));
    notify(*c, 'c', seq);
    tx.commit();
  }

  void record_iteration(std::string_view id, const IterationUpdate& update,
                        const SwarmState& swarm) override {
    const std::int64_t seq = sequence_of(id);
    const std::size_t iteration = update.entry.iteration;
    const auto t = SteadyClock::now();
    bool due = false;
    {
      const std::lock_guard lock(mutex_);
      auto cadence = cadence_.find(seq);
      if (cadence == cadence_.end()) cadence = cadence_.emplace(seq, Cadence{0, t}).first;
      due = (options_.checkpoint_every > 0 &&
             iteration >= cadence->second.iteration + options_.checkpoint_every) ||
            (options_.checkpoint_seconds > 0.0 &&
             std::chrono::duration<double>(t - cadence->second.time).count() >=
                 options_.checkpoint_seconds);
    }
    auto c = pool_.acquire();
    pg::Transaction tx(*c);
    std::vector<pg::Param> p{param(to_int(update.progress.iteration)),
                             param(to_int(update.progress.iterations)),
                             param(to_int(update.progress.evaluations))};
    push_best(p, update.best);
    p.push_back(param(update.elapsed_seconds));
    p.push_back(param(seq));
    const std::string where = fence(seq, p);
    const pg::Result r = c->exec(
        "UPDATE jobs SET iteration = $1, iterations = $2, evaluations = $3, best_cost = $4, "
        "best_status = $5, best_gains = $6, run_seconds = $7 WHERE sequence = $8" +
            where,
        p);
    if (r.affected() == 0) lost(*c, seq, id);
    (void)c->exec(
        "INSERT INTO history (job, iteration, entry) VALUES ($1, $2, $3)",
        {param(seq), param(to_int(iteration)), param(std::string_view(update.entry.json))});
    if (due) write_checkpoint(*c, seq, swarm, update.best, update.elapsed_seconds);
    notify(*c, 'p', seq);
    tx.commit();
    if (due) {
      const std::lock_guard lock(mutex_);
      cadence_[seq] = Cadence{swarm.iteration, t};
    }
  }

  void finish(std::string_view id, const JobOutcome& outcome) override {
    const std::int64_t seq = sequence_of(id);
    auto c = pool_.acquire();
    pg::Transaction tx(*c);
    std::vector<pg::Param> p{param(to_string(outcome.status))};
    if (outcome.error) {
      p.push_back(param(std::string_view(outcome.error->code)));
      p.push_back(param(std::string_view(outcome.error->message)));
    } else {
      p.insert(p.end(), 2, std::nullopt);
    }
    p.push_back(outcome.stop_reason ? param(std::string_view(*outcome.stop_reason)) : pg::Param{});
    p.push_back(param(to_ns(outcome.finished_at)));
    if (outcome.progress) {
      p.push_back(param(to_int(outcome.progress->iteration)));
      p.push_back(param(to_int(outcome.progress->iterations)));
      p.push_back(param(to_int(outcome.progress->evaluations)));
    } else {
      p.insert(p.end(), 3, std::nullopt);
    }
    p.push_back(param(outcome.best.has_value()));
    push_best(p, outcome.best);
    p.push_back(param(seq));
    const std::string where = fence(seq, p);
    const pg::Result r = c->exec(
        "UPDATE jobs SET status = $1, error_code = $2, error_message = $3, stop_reason = $4, "
        "finished_at = $5, iteration = coalesce($6, iteration), "
        "iterations = coalesce($7, iterations), evaluations = coalesce($8, evaluations), "
        "best_cost = CASE WHEN $9 THEN $10::double precision ELSE best_cost END, "
        "best_status = CASE WHEN $9 THEN $11 ELSE best_status END, "
        "best_gains = CASE WHEN $9 THEN $12 ELSE best_gains END, "
        "lease_expires_at = NULL WHERE sequence = $13" +
            where,
        p);
    if (r.affected() == 0) lost(*c, seq, id);
    (void)c->exec("DELETE FROM results WHERE job = $1", {param(seq)});
    if (outcome.result) {
      (void)c->exec("INSERT INTO results (job, document) VALUES ($1, $2)",
                    {param(seq), param(std::string_view(dump(*outcome.result)))});
    }
    (void)c->exec("DELETE FROM checkpoints WHERE job = $1", {param(seq)});
    notify(*c, 'f', seq);
    tx.commit();
    const std::lock_guard lock(mutex_);
    cadence_.erase(seq);
    held_.erase(seq);
  }

  ResumePoint rewind(std::string_view id) override {
    const std::int64_t seq = sequence_of(id);
    auto c = pool_.acquire();
    pg::Transaction tx(*c);
    std::vector<pg::Param> p{param(seq)};
    const std::string where = fence(seq, p);
    // Locks the row (and checks the lease) before anything changes; a claimed job that ended
    // meanwhile is never brought back.
    const bool claimed = where.find("lease_generation = $") != std::string::npos;
    const pg::Result r =
        c->exec("SELECT 1 FROM jobs WHERE sequence = $1" + where +
                    (claimed ? " AND status IN ('queued', 'running')" : "") + " FOR UPDATE",
                p);
    if (r.rows() == 0) lost(*c, seq, id);
    ResumePoint point = rewind_locked(*c, seq);
    notify(*c, 'p', seq);
    tx.commit();
    return point;
  }

  void suspend(std::string_view id, const std::optional<SwarmState>& swarm) override {
    const std::int64_t seq = sequence_of(id);
    auto c = pool_.acquire();
    pg::Transaction tx(*c);
    std::vector<pg::Param> p{param(seq)};
    const std::string where = fence(seq, p);
    const pg::Result r = c->exec(
        "SELECT iteration, best_cost, best_status, best_gains, run_seconds FROM jobs "
        "WHERE sequence = $1 AND status IN ('queued', 'running')" +
            where + " FOR UPDATE",
        p);
    if (r.rows() == 0) lost(*c, seq, id);
    // The swarm is the state after the last recorded iteration; anything else is not kept.
    if (swarm && swarm->iteration > 0 && to_size(r.integer(0, 0)) == swarm->iteration) {
      std::optional<JobBest> best;
      if (!r.is_null(0, 3)) {
        best = JobBest{r.is_null(0, 1) ? std::nan("") : r.real(0, 1), r.text(0, 2),
                       json::parse(r.text(0, 3))};
      }
      write_checkpoint(*c, seq, *swarm, best, r.real(0, 4));
    }
    // The job stays running; another replica (or this one, at its next start) takes it up.
    (void)c->exec("UPDATE jobs SET lease_expires_at = NULL WHERE sequence = $1", {param(seq)});
    notify(*c, 'q', seq);
    tx.commit();
    const std::lock_guard lock(mutex_);
    cadence_.erase(seq);
    held_.erase(seq);
  }

  bool purge(std::string_view id) override {
    const auto seq = job_sequence(id);
    if (!seq) return false;
    auto c = pool_.acquire();
    const pg::Result r = c->exec(
        "DELETE FROM jobs WHERE sequence = $1 AND status IN ('succeeded', 'failed', "
        "'cancelled')",
        {param(static_cast<std::int64_t>(*seq))});
    return r.affected() > 0;
  }

  std::size_t purge_finished_before(TimePoint cutoff) override {
    std::size_t total = 0;
    for (;;) {
      auto c = pool_.acquire();
      const pg::Result r = c->exec(
          "DELETE FROM jobs WHERE sequence IN (SELECT sequence FROM jobs WHERE finished_at < $1 "
          "AND status IN ('succeeded', 'failed', 'cancelled') LIMIT 256)",
          {param(to_ns(cutoff))});
      total += r.affected();
      if (r.affected() < 256) return total;
    }
  }

  void probe_write() override {
    auto c = pool_.acquire();
    (void)c->exec(
        "INSERT INTO replicas (id, started_at, seen_at) VALUES ($1, now(), now()) "
        "ON CONFLICT (id) DO UPDATE SET seen_at = now()",
        {param(std::string_view(replica_))});
  }

  // --- JobStore reads --------------------------------------------------------------------------

  std::optional<JobSummary> find(std::string_view id) const override {
    const auto seq = job_sequence(id);
    if (!seq) return std::nullopt;
    auto c = pool_.acquire();
    const pg::Result r =
        c->exec("SELECT " + std::string(kSummaryColumns) + " FROM jobs WHERE sequence = $1",
                {param(static_cast<std::int64_t>(*seq))});
    if (r.rows() == 0) return std::nullopt;
    return read_summary(r, 0);
  }

  std::optional<JobSummary> find_by_idempotency_key(std::string_view key) const override {
    auto c = pool_.acquire();
    const pg::Result r =
        c->exec("SELECT " + std::string(kSummaryColumns) + " FROM jobs WHERE idempotency_key = $1",
                {param(key)});
    if (r.rows() == 0) return std::nullopt;
    return read_summary(r, 0);
  }

  JobPage list(const JobQuery& query) const override {
    auto c = pool_.acquire();
    const std::uint64_t before = std::min<std::uint64_t>(query.before_sequence.value_or(UINT64_MAX),
                                                         static_cast<std::uint64_t>(INT64_MAX));
    const pg::Result r =
        c->exec("SELECT " + std::string(kSummaryColumns) +
                    " FROM jobs WHERE ($1::text IS NULL OR status = $1) AND sequence < $2 "
                    "ORDER BY sequence DESC LIMIT $3",
                {query.status ? param(to_string(*query.status)) : pg::Param{},
                 param(static_cast<std::int64_t>(before)), param(to_int(query.limit) + 1)});
    JobPage page;
    for (int i = 0; i < r.rows(); ++i) {
      if (page.jobs.size() == query.limit) {
        page.more = true;
        break;
      }
      page.jobs.push_back(read_summary(r, i));
    }
    return page;
  }

  JobCounts counts() const override {
    auto c = pool_.acquire();
    const pg::Result r = c->exec("SELECT status, count(*) FROM jobs GROUP BY status");
    JobCounts out;
    for (int i = 0; i < r.rows(); ++i) {
      if (const auto s = job_status_from_string(r.text(i, 0))) {
        out.by_status[static_cast<std::size_t>(*s)] = to_size(r.integer(i, 1));
      }
    }
    return out;
  }

  std::optional<std::vector<HistoryEntry>> history(std::string_view id,
                                                   std::size_t since) const override {
    const auto seq = job_sequence(id);
    if (!seq) return std::nullopt;
    auto c = pool_.acquire();
    // One statement: the job's existence and its entries are one snapshot.
    const pg::Result r = c->exec(
        "SELECT j.sequence, h.entry, h.iteration FROM jobs j LEFT JOIN history h ON h.job = "
        "j.sequence AND "
        "h.iteration > $2 WHERE j.sequence = $1 ORDER BY h.iteration",
        {param(static_cast<std::int64_t>(*seq)),
         param(static_cast<std::int64_t>(std::min<std::size_t>(since, INT64_MAX)))});
    if (r.rows() == 0) return std::nullopt;
    std::vector<HistoryEntry> out;
    for (int i = 0; i < r.rows(); ++i) {
      if (!r.is_null(i, 1)) out.push_back(HistoryEntry{to_size(r.integer(i, 2)), r.text(i, 1)});
    }
    return out;
  }

  std::optional<std::string> result(std::string_view id) const override {
    const auto seq = job_sequence(id);
    if (!seq) return std::nullopt;
    auto c = pool_.acquire();
    const pg::Result r = c->exec("SELECT document FROM results WHERE job = $1",
                                 {param(static_cast<std::int64_t>(*seq))});
    if (r.rows() == 0) return std::nullopt;
    return r.text(0, 0);
  }

  bool durable() const override { return true; }

  std::vector<JobSummary> unfinished() const override {
    auto c = pool_.acquire();
    const pg::Result r = c->exec("SELECT " + std::string(kSummaryColumns) +
                                 " FROM jobs WHERE status IN ('queued', 'running') ORDER BY "
                                 "sequence");
    std::vector<JobSummary> out;
    for (int i = 0; i < r.rows(); ++i) out.push_back(read_summary(r, i));
    return out;
  }

  // --- SharedJobStore --------------------------------------------------------------------------

  const std::string& replica_id() const override { return replica_; }
  std::chrono::milliseconds lease_duration() const override { return options_.lease; }

  std::optional<ClaimedJob> claim() override {
    // Never a job this replica still has (running, parked, or lost but not yet released).
    std::string mine = "{";
    {
      const std::lock_guard lock(mutex_);
      for (const auto& [seq, h] : held_) {
        if (mine.size() > 1) mine += ',';
        mine += std::to_string(seq);
      }
    }
    mine += '}';
    auto c = pool_.acquire();
    const auto sent = SteadyClock::now();
    pg::Transaction tx(*c);
    // Jobs another replica left running (its lease ran out) first, then the queue in
    // submission order; rows another claim holds are skipped, not waited for.
    const pg::Result pick = c->exec(
        "SELECT sequence FROM jobs WHERE status IN ('queued', 'running') AND "
        "(lease_expires_at IS NULL OR lease_expires_at < clock_timestamp()) AND "
        "sequence <> ALL ($1::bigint[]) "
        "ORDER BY (status = 'running') DESC, sequence LIMIT 1 FOR UPDATE SKIP LOCKED",
        {param(mine)});
    if (pick.rows() == 0) {
      tx.commit();
      return std::nullopt;
    }
    const std::int64_t seq = pick.integer(0, 0);
    const pg::Result g = c->exec(
        "UPDATE jobs SET lease_owner = $2, lease_generation = lease_generation + 1, "
        "lease_expires_at = clock_timestamp() + $3 * interval '1 millisecond' "
        "WHERE sequence = $1 RETURNING lease_generation",
        {param(seq), param(std::string_view(replica_)),
         param(static_cast<std::int64_t>(options_.lease.count()))});
    ClaimedJob claimed;
    claimed.generation = static_cast<std::uint64_t>(g.integer(0, 0));
    claimed.resume = rewind_locked(*c, seq);
    const pg::Result s = c->exec(
        "SELECT " + std::string(kSummaryColumns) + " FROM jobs WHERE sequence = $1", {param(seq)});
    claimed.job = read_summary(s, 0);
    tx.commit();
    const std::lock_guard lock(mutex_);
    held_[seq] = Held{claimed.generation, sent + options_.lease};
    return claimed;
  }

  LeaseRenewal renew_leases() override {
    std::map<std::int64_t, std::uint64_t> snapshot;
    {
      const std::lock_guard lock(mutex_);
      for (const auto& [seq, h] : held_) {
        if (!h.lost) snapshot.emplace(seq, h.generation);
      }
    }
    LeaseRenewal out;
    if (snapshot.empty()) return out;
    std::string seqs = "{";
    std::string gens = "{";
    for (const auto& [seq, gen] : snapshot) {
      if (seqs.size() > 1) {
        seqs += ',';
        gens += ',';
      }
      seqs += std::to_string(seq);
      gens += std::to_string(gen);
    }
    seqs += '}';
    gens += '}';
    const auto sent = SteadyClock::now();
    auto c = pool_.acquire();
    const pg::Result r = c->exec(
        "UPDATE jobs j SET lease_expires_at = clock_timestamp() + $3 * interval '1 millisecond' "
        "FROM unnest($1::bigint[], $2::bigint[]) AS h (seq, gen) "
        "WHERE j.sequence = h.seq AND j.lease_generation = h.gen AND j.lease_owner = $4 AND "
        "j.lease_expires_at > clock_timestamp() RETURNING j.sequence, j.cancel_requested",
        {param(seqs), param(gens), param(static_cast<std::int64_t>(options_.lease.count())),
         param(std::string_view(replica_))});
    std::map<std::int64_t, bool> renewed;
    for (int i = 0; i < r.rows(); ++i) renewed.emplace(r.integer(i, 0), r.boolean(i, 1));
    const std::lock_guard lock(mutex_);
    for (const auto& [seq, gen] : snapshot) {
      const auto h = held_.find(seq);
      if (h == held_.end() || h->second.generation != gen || h->second.lost) continue;
      const auto it = renewed.find(seq);
      if (it == renewed.end()) {
        out.lost.push_back(job_id(static_cast<std::uint64_t>(seq)));
        h->second.lost = true;
        continue;
      }
      h->second.deadline = sent + options_.lease;
      ++renewals_;
      if (it->second) out.cancel_requested.push_back(job_id(static_cast<std::uint64_t>(seq)));
    }
    return out;
  }

  std::vector<std::string> overdue_leases() override {
    const auto t = SteadyClock::now();
    std::vector<std::string> out;
    const std::lock_guard lock(mutex_);
    for (auto& [seq, h] : held_) {
      if (!h.lost && h.deadline <= t) {
        h.lost = true;  // given up: the database may hand it to another replica any moment
        out.push_back(job_id(static_cast<std::uint64_t>(seq)));
      }
    }
    return out;
  }

  void release(std::string_view id) noexcept override {
    try {
      const std::int64_t seq = sequence_of(id);
      std::uint64_t generation = 0;
      {
        const std::lock_guard lock(mutex_);
        const auto h = held_.find(seq);
        if (h == held_.end()) return;
        generation = h->second.generation;
        held_.erase(h);
        cadence_.erase(seq);
      }
      auto c = pool_.acquire();
      pg::Transaction tx(*c);
      const pg::Result r = c->exec(
          "UPDATE jobs SET lease_expires_at = NULL WHERE sequence = $1 AND lease_generation = $2",
          {param(seq), param(generation)});
      if (r.affected() > 0) notify(*c, 'q', seq);
      tx.commit();
    } catch (...) {
      // The lease runs out by itself.
    }
  }

  RemoteCancel request_cancel(std::string_view id) override {
    const auto seq = job_sequence(id);
    if (!seq) return RemoteCancel::not_found;
    const auto s = static_cast<std::int64_t>(*seq);
    auto c = pool_.acquire();
    pg::Transaction tx(*c);
    const pg::Result r = c->exec(
        "SELECT status, lease_expires_at IS NOT NULL AND lease_expires_at > clock_timestamp() "
        "FROM jobs WHERE sequence = $1 FOR UPDATE",
        {param(s)});
    if (r.rows() == 0) return RemoteCancel::not_found;
    const std::string status = r.text(0, 0);
    const bool leased = r.boolean(0, 1);
    RemoteCancel out = RemoteCancel::requested;
    if (status != "queued" && status != "running") {
      return RemoteCancel::already_finished;
    } else if (status == "queued" && !leased) {
      // Nobody has it: it ends here.
      (void)c->exec(
          "UPDATE jobs SET status = 'cancelled', stop_reason = 'cancelled', finished_at = $2, "
          "cancel_requested = true WHERE sequence = $1",
          {param(s), param(to_ns(std::chrono::system_clock::now()))});
      (void)c->exec("DELETE FROM checkpoints WHERE job = $1", {param(s)});
      notify(*c, 'f', s);
      out = RemoteCancel::cancelled;
    } else {
      // Its replica stops it within one heartbeat (or at once, by the notification); a job
      // whose replica died ends cancelled when another replica claims it.
      (void)c->exec("UPDATE jobs SET cancel_requested = true WHERE sequence = $1", {param(s)});
      notify(*c, 'c', s);
    }
    tx.commit();
    return out;
  }

  std::size_t queued_count() const override {
    auto c = pool_.acquire();
    const pg::Result r = c->exec("SELECT count(*) FROM jobs WHERE status = 'queued'");
    return to_size(r.integer(0, 0));
  }

  void set_listener(std::function<void(StoreEvent, const std::string&)> listener) override {
    const std::lock_guard lock(call_mutex_);
    listener_fn_ = std::move(listener);
  }

  std::uint64_t lease_renewals() const override {
    const std::lock_guard lock(mutex_);
    return renewals_;
  }

  std::size_t leases_held() const override {
    const std::lock_guard lock(mutex_);
    return static_cast<std::size_t>(
        std::count_if(held_.begin(), held_.end(), [](const auto& h) { return !h.second.lost; }));
  }

 private:
  struct Cadence {
    std::size_t iteration = 0;
    SteadyClock::time_point time;
  };
  struct Held {
    std::uint64_t generation = 0;
    SteadyClock::time_point deadline;  ///< by this replica's clock: given up after it
    bool lost = false;                 ///< every further write is refused, until release()
  };

  static pg::ConnectOptions connect_options(const PostgresStoreOptions& o,
                                            const std::string& replica) {
    pg::ConnectOptions c;
    c.uri = o.uri;
    c.password = o.password;
    c.application_name = "ehatune " + replica;
    // A dead link is noticed well within a lease.
    c.network_timeout =
        std::clamp(o.lease / 2, std::chrono::milliseconds(1000), std::chrono::milliseconds(10000));
    return c;
  }

  /// The WHERE clause that fences a write of `seq` (parameters appended to `p`): this replica's
  /// lease generation, still in force, when it holds the job; otherwise nobody may hold it.
  std::string fence(std::int64_t seq, std::vector<pg::Param>& p) const {
    const std::lock_guard lock(mutex_);
    const auto h = held_.find(seq);
    if (h == held_.end()) return " AND lease_generation = 0";  // only a job never claimed
    if (h->second.lost) return " AND false";
    p.push_back(param(h->second.generation));
    return " AND lease_generation = $" + std::to_string(p.size()) +
           " AND lease_expires_at > clock_timestamp()";
  }

  /// After a fenced write changed nothing: a missing job is a programming error, otherwise the
  /// lease is gone (forgotten here) and LeaseLost is thrown.
  [[noreturn]] void lost(pg::Connection& c, std::int64_t seq, std::string_view id) {
    const pg::Result r = c.exec("SELECT 1 FROM jobs WHERE sequence = $1", {param(seq)});
    if (r.rows() == 0) throw std::logic_error("job store: no job " + std::string(id));
    {
      const std::lock_guard lock(mutex_);
      if (const auto h = held_.find(seq); h != held_.end()) h->second.lost = true;
      cadence_.erase(seq);
    }
    throw LeaseLost(std::string(id));
  }

  /// Rewinds a locked job to its last checkpoint (see JobStore::rewind) in the caller's
  /// transaction.
  ResumePoint rewind_locked(pg::Connection& c, std::int64_t seq) {
    ResumePoint point;
    std::size_t evaluations = 0;
    std::optional<JobBest> best;
    {
      const pg::Result r = c.exec(
          "SELECT iteration, evaluations, swarm, best_cost, best_status, best_gains, run_seconds "
          "FROM checkpoints WHERE job = $1",
          {param(seq)});
      if (r.rows() > 0) {
        try {
          SwarmState s = wire::swarm_state_from_json(json::parse(r.text(0, 2)));
          if (s.iteration == to_size(r.integer(0, 0))) {
            evaluations = to_size(r.integer(0, 1));
            point.elapsed_seconds = r.real(0, 6);
            if (!r.is_null(0, 5)) {
              best = JobBest{r.is_null(0, 3) ? std::nan("") : r.real(0, 3), r.text(0, 4),
                             json::parse(r.text(0, 5))};
            }
            point.swarm = std::move(s);
          }
        } catch (const std::exception&) {
          // An unreadable checkpoint: the job starts afresh rather than not at all.
        }
      }
    }
    const std::size_t kept = point.swarm ? point.swarm->iteration : 0;
    {
      const pg::Result r = c.exec(
          "SELECT entry, iteration FROM history WHERE job = $1 AND iteration <= $2 ORDER "
          "BY iteration",
          {param(seq), param(to_int(kept))});
      for (int i = 0; i < r.rows(); ++i) {
        point.history.push_back(HistoryEntry{to_size(r.integer(i, 1)), r.text(i, 0)});
      }
    }
    if (point.history.size() != kept) {
      point = ResumePoint{};
      evaluations = 0;
      best.reset();
    }
    const std::size_t from = point.swarm ? point.swarm->iteration : 0;
    (void)c.exec("DELETE FROM history WHERE job = $1 AND iteration > $2",
                 {param(seq), param(to_int(from))});
    if (!point.swarm) (void)c.exec("DELETE FROM checkpoints WHERE job = $1", {param(seq)});
    std::vector<pg::Param> p{param(to_int(from)), param(to_int(evaluations))};
    push_best(p, best);
    p.push_back(param(point.elapsed_seconds));
    p.push_back(param(seq));
    (void)c.exec(
        "UPDATE jobs SET status = 'queued', iteration = $1, evaluations = $2, best_cost = $3, "
        "best_status = $4, best_gains = $5, run_seconds = $6 WHERE sequence = $7",
        p);
    const std::lock_guard lock(mutex_);
    cadence_.erase(seq);
    return point;
  }

  void write_checkpoint(pg::Connection& c, std::int64_t seq, const SwarmState& swarm,
                        const std::optional<JobBest>& best, double run_seconds) {
    std::vector<pg::Param> p{param(seq), param(to_int(swarm.iteration)),
                             param(to_int(swarm.evaluations)),
                             param(std::string_view(dump(wire::to_json(swarm))))};
    push_best(p, best);
    p.push_back(param(to_ns(std::chrono::system_clock::now())));
    p.push_back(param(run_seconds));
    (void)c.exec(
        "INSERT INTO checkpoints (job, iteration, evaluations, swarm, best_cost, best_status, "
        "best_gains, written_at, run_seconds) VALUES ($1, $2, $3, $4, $5, $6, $7, $8, $9) "
        "ON CONFLICT (job) DO UPDATE SET iteration = EXCLUDED.iteration, "
        "evaluations = EXCLUDED.evaluations, swarm = EXCLUDED.swarm, "
        "best_cost = EXCLUDED.best_cost, best_status = EXCLUDED.best_status, "
        "best_gains = EXCLUDED.best_gains, written_at = EXCLUDED.written_at, "
        "run_seconds = EXCLUDED.run_seconds",
        p);
  }

  /// Creates or migrates the schema: each step in its own transaction under the advisory lock,
  /// so replicas that start at once apply each step once.
  void migrate(pg::Connection& c) {
    for (const Migration& m : migrations()) {
      pg::Transaction tx(c);
      (void)c.exec("SELECT pg_advisory_xact_lock($1)", {param(kMigrationLock)});
      const pg::Result t = c.exec(
          "SELECT to_regclass('ehatune_schema_migrations') IS NOT NULL, "
          "to_regclass('jobs') IS NOT NULL");
      if (!t.boolean(0, 0) && t.boolean(0, 1)) {
        throw StoreError(StoreError::Kind::incompatible,
                         "job database " + c.where() +
                             " holds a table \"jobs\" of another application; give ehatune a "
                             "database of its own (it was left untouched)");
      }
      (void)c.exec(
          "CREATE TABLE IF NOT EXISTS ehatune_schema_migrations (version INTEGER PRIMARY KEY, "
          "description TEXT NOT NULL, applied_at TIMESTAMPTZ NOT NULL DEFAULT now())");
      const pg::Result v =
          c.exec("SELECT coalesce(max(version), 0) FROM ehatune_schema_migrations");
      const std::int64_t version = v.integer(0, 0);
      if (version > kSchemaVersion) {
        throw StoreError(StoreError::Kind::incompatible,
                         "job database " + c.where() + " has schema " + std::to_string(version) +
                             ", newer than this ehatune's " + std::to_string(kSchemaVersion) +
                             "; upgrade ehatune (the database was left untouched)");
      }
      if (version >= m.version) {
        tx.commit();
        continue;
      }
      // One statement per ';' line end: PQexecParams takes one statement at a time.
      std::string_view rest = m.sql;
      while (!rest.empty()) {
        const auto end = rest.find(";\n");
        const std::string_view stmt = rest.substr(0, end);
        if (stmt.find_first_not_of(" \n") != std::string_view::npos) (void)c.exec(stmt);
        if (end == std::string_view::npos) break;
        rest = rest.substr(end + 2);
      }
      (void)c.exec("INSERT INTO ehatune_schema_migrations (version, description) VALUES ($1, $2)",
                   {param(static_cast<std::int64_t>(m.version)), param(m.description)});
      tx.commit();
    }
  }

  /// Calls the listener under call_mutex_: once set_listener returns, no call of the one it
  /// replaced is in flight.
  void emit(StoreEvent e, const std::string& id) {
    const std::lock_guard lock(call_mutex_);
    if (listener_fn_) listener_fn_(e, id);
  }

  bool stopping() {
    const std::lock_guard lock(listener_mutex_);
    return stopping_;
  }

  void sweep() {
    try {
      (void)purge_finished_before(std::chrono::system_clock::now() - options_.retention);
    } catch (const std::exception&) {
      // Tried again at the next sweep.
    }
  }

  /// Receives the notifications; reports StoreEvent::unknown every poll period while it cannot,
  /// and reconnects. Also runs the retention sweep.
  void listen_loop() {
    using namespace std::chrono;
    const auto sweep_period = std::clamp<milliseconds>(
        duration_cast<milliseconds>(options_.retention) / 10, seconds(1), hours(1));
    auto next_sweep = SteadyClock::now() + sweep_period;
    std::unique_ptr<pg::Connection> c;
    while (!stopping()) {
      if (options_.retention.count() > 0 && SteadyClock::now() >= next_sweep) {
        sweep();
        next_sweep = SteadyClock::now() + sweep_period;
      }
      if (!c || !c->ok()) {
        try {
          c.reset();
          c = std::make_unique<pg::Connection>(pool_.options());
          (void)c->exec(std::string("LISTEN ") + kChannel);
          emit(StoreEvent::unknown, {});  // whatever happened while not listening
        } catch (const std::exception&) {
          c.reset();
          emit(StoreEvent::unknown, {});
          pollfd w{wake_fd_, POLLIN, 0};
          (void)::poll(&w, wake_fd_ >= 0 ? 1 : 0, static_cast<int>(options_.poll.count()));
          continue;
        }
      }
      std::array<pollfd, 2> p{pollfd{PQsocket(c->handle()), POLLIN, 0},
                              pollfd{wake_fd_, POLLIN, 0}};
      const int ready =
          ::poll(p.data(), wake_fd_ >= 0 ? 2 : 1, static_cast<int>(options_.poll.count()));
      if (ready < 0 || (p[1].revents & POLLIN) != 0) continue;
      if (ready > 0 && PQconsumeInput(c->handle()) == 0) {
        c.reset();
        continue;
      }
      while (PGnotify* n = PQnotifies(c->handle())) {
        const std::string payload = n->extra ? n->extra : "";
        PQfreemem(n);
        if (payload.size() < 3 || payload[1] != ':') continue;
        const std::string id = "job-" + payload.substr(2);
        switch (payload[0]) {
          case 'q':
            emit(StoreEvent::queued, id);
            break;
          case 'p':
            emit(StoreEvent::progress, id);
            break;
          case 'c':
            emit(StoreEvent::cancel, id);
            break;
          case 'f':
            emit(StoreEvent::finished, id);
            break;
          default:
            emit(StoreEvent::unknown, id);
        }
      }
    }
  }

  PostgresStoreOptions options_;
  std::string replica_;
  mutable pg::Pool pool_;

  mutable std::mutex mutex_;  // held_, cadence_, renewals_
  std::map<std::int64_t, Held> held_;
  std::map<std::int64_t, Cadence> cadence_;
  std::uint64_t renewals_ = 0;

  std::mutex listener_mutex_;  // stopping_
  std::mutex call_mutex_;      // listener_fn_ and its calls
  std::function<void(StoreEvent, const std::string&)> listener_fn_;
  bool stopping_ = false;
  int wake_fd_ = -1;  ///< written once to wake the listener for the end
  std::thread listener_;
};

}  // namespace

bool is_postgres_uri(std::string_view db) {
  return db.starts_with("postgresql://") || db.starts_with("postgres://");
}

void validate(const PostgresStoreOptions& options) {
  if (!is_postgres_uri(options.uri)) {
    throw std::invalid_argument("db: a PostgreSQL URI starts with postgresql:// (got \"" +
                                redact_postgres_uri(options.uri) + "\")");
  }
  if (options.lease < std::chrono::milliseconds(300)) {
    throw std::invalid_argument("lease-seconds: must be at least 0.3 s (got " +
                                std::to_string(options.lease.count()) + " ms)");
  }
  if (options.checkpoint_every == 0 && !(options.checkpoint_seconds > 0.0)) {
    throw std::invalid_argument("checkpoint-every 0 needs checkpoint-seconds > 0");
  }
  if (options.connections == 0) throw std::invalid_argument("postgres: connections must be >= 1");
  if (options.poll.count() <= 0) throw std::invalid_argument("postgres: poll must be positive");
}

std::unique_ptr<SharedJobStore> open_postgres_job_store(const PostgresStoreOptions& options) {
  return std::make_unique<PostgresJobStore>(options);
}

PostgresStoreOptions postgres_store_options(const ServerConfig& config) {
  PostgresStoreOptions o;
  o.uri = config.db;
  o.password = config.db_password;
  o.replica_id = config.replica_id;
  o.lease = std::chrono::milliseconds(static_cast<std::int64_t>(config.lease_seconds * 1000.0));
  o.checkpoint_every = config.checkpoint_every;
  o.checkpoint_seconds = config.checkpoint_seconds;
  o.retention = config.retention;
  o.connections = std::max<std::size_t>(4, config.max_running_jobs + 2);
  return o;
}

int postgres_schema_version() {
  return kSchemaVersion;
}

std::string redact_postgres_uri(std::string_view uri) {
  return detail::pg::redact(uri);
}

}  // namespace ehatune::server
