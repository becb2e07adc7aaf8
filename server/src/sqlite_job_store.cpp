// The SQLite JobStore. One writer connection (the job manager's calls, one transaction each,
// under the write mutex) and a pool of read-only connections for the HTTP handlers, each used by
// one reader at a time, so that reads never wait for a write's fsync nor for each other (WAL lets
// readers see the last committed state while a write is in progress). A ":memory:" database has
// one connection for both.

#include "ehatune/server/sqlite_job_store.hpp"

#include <fcntl.h>
#include <sqlite3.h>
#include <sys/file.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <condition_variable>
#include <cstring>
#include <map>
#include <mutex>
#include <stdexcept>
#include <string>
#include <thread>
#include <type_traits>
#include <vector>

#include "ehatune/wire/swarm_state_json.hpp"
#include "sqlite.hpp"
#include "sqlite_schema.hpp"
#include "store_columns.hpp"

namespace ehatune::server {

namespace {

using detail::sqlite::Database;
using detail::sqlite::Query;
using detail::sqlite::Statement;
using detail::sqlite::Transaction;
using nlohmann::json;
using SteadyClock = std::chrono::steady_clock;

constexpr const char* kInMemory = ":memory:";

using detail::dump;
using detail::from_ns;
using detail::kSummaryColumns;
using detail::sequence_of;
using detail::to_int;
using detail::to_ns;
using detail::to_size;

JobSummary read_summary(const Statement& s) {
  JobSummary j;
  j.sequence = static_cast<std::uint64_t>(s.integer(0));
  j.id = job_id(j.sequence);
  j.name = s.text(1);
  const std::string status = s.text(2);
  const auto parsed = job_status_from_string(status);
  if (!parsed) throw std::runtime_error("job store: unknown status \"" + status + "\"");
  j.status = *parsed;
  j.spec = json::parse(s.text(3));
  j.fingerprint = s.text(4);
  j.idempotency_key = s.optional_text(5).value_or("");
  j.progress.iteration = to_size(s.integer(6));
  j.progress.iterations = to_size(s.integer(7));
  j.progress.evaluations = to_size(s.integer(8));
  if (!s.is_null(11)) {
    // NaN has no SQLite REAL: it reads back as NULL.
    const double cost = s.is_null(9) ? std::nan("") : s.real(9);
    j.best = JobBest{cost, s.text(10), json::parse(s.text(11))};
  }
  j.created_at = from_ns(s.integer(12));
  if (const auto t = s.optional_integer(13)) j.started_at = from_ns(*t);
  if (const auto t = s.optional_integer(14)) j.finished_at = from_ns(*t);
  if (const auto code = s.optional_text(15)) j.error = JobError{*code, s.text(16)};
  j.stop_reason = s.optional_text(17);
  j.cancel_requested = s.integer(18) != 0;
  j.has_result = s.integer(19) != 0;
  j.run_seconds = s.real(20);
  return j;
}

/// Binds a JobBest (or NULLs) to three consecutive parameters from `first`.
void bind_best(Statement& s, int first, const std::optional<JobBest>& best) {
  if (best) {
    s.bind(first, best->cost).bind(first + 1, std::string_view(best->status));
    s.bind(first + 2, std::string_view(dump(best->gains)));
  } else {
    s.bind_null(first).bind_null(first + 1).bind_null(first + 2);
  }
}

/// An exclusive flock on `<path>.lock`, held while the store lives: one service per database.
class LockFile {
 public:
  explicit LockFile(const std::string& db_path) : path_(db_path + ".lock") {
    fd_ = ::open(path_.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    // A lock file another user left: a read-only descriptor locks as well.
    if (fd_ < 0 && errno == EACCES) fd_ = ::open(path_.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd_ < 0) {
      const int e = errno;
      const bool denied = e == EACCES || e == EROFS || e == EPERM;
      throw StoreError(denied ? StoreError::Kind::read_only : StoreError::Kind::unavailable,
                       "job database " + db_path + ": cannot create the lock file " + path_ + ": " +
                           std::strerror(e) +
                           (denied ? " (its directory is not writable by this user)" : ""));
    }
    if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
      char pid[32] = {};
      const ssize_t n = ::pread(fd_, pid, sizeof pid - 1, 0);
      std::string holder = n > 0 ? std::string(pid, static_cast<std::size_t>(n)) : "";
      holder.erase(holder.find_last_not_of(" \n") + 1);
      ::close(fd_);
      throw StoreError(StoreError::Kind::in_use,
                       "job database " + db_path + " is in use by another ehatune serve" +
                           (holder.empty() ? "" : " (pid " + holder + ")") +
                           "; one service per database");
    }
    const std::string pid = std::to_string(::getpid()) + "\n";
    if (::ftruncate(fd_, 0) == 0) {
      [[maybe_unused]] const ssize_t n = ::pwrite(fd_, pid.data(), pid.size(), 0);
    }
  }
  ~LockFile() { ::close(fd_); }  // releases the flock
  LockFile(const LockFile&) = delete;
  LockFile& operator=(const LockFile&) = delete;

 private:
  std::string path_;
  int fd_ = -1;
};

/// Read-only connections to a file database, each lent to one reader at a time: a free one, or a
/// new one while fewer than kMaxReaders are open (beyond that a reader waits for one to come
/// back, which takes one short read).
class ReaderPool {
 public:
  static constexpr std::size_t kMaxReaders = 8;

  ReaderPool(std::string path, std::chrono::milliseconds busy_timeout)
      : path_(std::move(path)), busy_timeout_(busy_timeout) {
    free_.push_back(open());  // a file that cannot be read fails at start
    opened_ = 1;
  }

  template <class F>
  auto run(F& f) -> std::invoke_result_t<F&, Database&> {
    std::unique_ptr<Database> db = take();
    struct Back {
      ReaderPool& pool;
      std::unique_ptr<Database>& db;
      ~Back() { pool.give_back(std::move(db)); }
    } back{*this, db};
    return f(*db);
  }

 private:
  std::unique_ptr<Database> open() const {
    auto db = std::make_unique<Database>(path_, SQLITE_OPEN_READONLY | SQLITE_OPEN_NOMUTEX);
    sqlite3_busy_timeout(db->handle(), static_cast<int>(busy_timeout_.count()));
    return db;
  }

  std::unique_ptr<Database> take() {
    std::unique_lock lock(mutex_);
    for (;;) {
      if (!free_.empty()) {
        std::unique_ptr<Database> db = std::move(free_.back());
        free_.pop_back();
        return db;
      }
      if (opened_ < kMaxReaders) {
        ++opened_;
        lock.unlock();
        try {
          return open();
        } catch (...) {
          const std::lock_guard again(mutex_);
          --opened_;
          throw;
        }
      }
      returned_.wait(lock);
    }
  }

  void give_back(std::unique_ptr<Database> db) {
    {
      const std::lock_guard lock(mutex_);
      free_.push_back(std::move(db));
    }
    returned_.notify_one();
  }

  std::string path_;
  std::chrono::milliseconds busy_timeout_;
  std::mutex mutex_;
  std::condition_variable returned_;
  std::vector<std::unique_ptr<Database>> free_;
  std::size_t opened_ = 0;
};

class SqliteJobStore final : public JobStore {
 public:
  explicit SqliteJobStore(const SqliteStoreOptions& options) : options_(options) {
    validate(options_);
    const bool file = options_.path != kInMemory;
    if (file) lock_ = std::make_unique<LockFile>(options_.path);
    writer_ = std::make_unique<Database>(
        options_.path, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_NOMUTEX);
    Database& db = *writer_;
    if (sqlite3_db_readonly(db.handle(), "main") == 1) {
      throw StoreError(StoreError::Kind::read_only,
                       "job database " + options_.path +
                           " is read-only for this user (check its owner and mode); it was left "
                           "untouched");
    }
    sqlite3_busy_timeout(db.handle(), static_cast<int>(options_.busy_timeout.count()));
    // The first read: a file that is not a database fails here (SQLITE_NOTADB).
    const int version = detail::schema_version(db);
    const bool fresh = version == 0;
    if (version > sqlite_schema_version()) detail::migrate(db, detail::migrations());  // refuses
    if (fresh) db.exec("PRAGMA auto_vacuum = INCREMENTAL");  // before anything is written
    if (file) {
      const auto mode = db.scalar_text("PRAGMA journal_mode = WAL");
      if (mode.value_or("") != "wal") {
        throw StoreError(StoreError::Kind::unavailable, "job database " + options_.path +
                                                            ": cannot switch to WAL mode (got \"" +
                                                            mode.value_or("") + "\")");
      }
    }
    db.exec("PRAGMA synchronous = FULL");  // a committed write survives a power cut
    db.exec("PRAGMA foreign_keys = ON");
    if (options_.integrity_check && !fresh) check_integrity(db);
    detail::migrate(db, detail::migrations());
    if (options_.max_page_count) {
      db.exec("PRAGMA max_page_count = " + std::to_string(*options_.max_page_count));
    }
    if (file) readers_ = std::make_unique<ReaderPool>(options_.path, options_.busy_timeout);
    if (options_.retention.count() > 0) {
      sweep();
      sweeper_ = std::thread([this] { sweeper_loop(); });
    }
  }

  ~SqliteJobStore() override {
    {
      const std::lock_guard lock(sweeper_mutex_);
      stopping_ = true;
    }
    sweeper_wake_.notify_all();
    if (sweeper_.joinable()) sweeper_.join();
  }

  SqliteJobStore(const SqliteJobStore&) = delete;
  SqliteJobStore& operator=(const SqliteJobStore&) = delete;

  // --- writes (the job manager) ----------------------------------------------------------------

  JobSummary insert(const NewJob& job) override {
    const std::lock_guard lock(write_mutex_);
    Database& db = *writer_;
    {
      Query q = db.query(
          "INSERT INTO jobs (name, status, spec, fingerprint, idempotency_key, iterations, "
          "created_at) VALUES (?, 'queued', ?, ?, ?, ?, ?)");
      q->bind(1, std::string_view(job.name))
          .bind(2, std::string_view(dump(job.spec)))
          .bind(3, std::string_view(job.fingerprint));
      if (job.idempotency_key.empty()) {
        q->bind_null(4);
      } else {
        q->bind(4, std::string_view(job.idempotency_key));
      }
      q->bind(5, to_int(job.iterations)).bind(6, to_ns(job.created_at)).run();
    }
    JobSummary s;
    s.sequence = static_cast<std::uint64_t>(db.last_insert_rowid());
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
    const std::lock_guard lock(write_mutex_);
    Database& db = *writer_;
    const std::int64_t seq = sequence_of(id);
    db.query(
          "UPDATE jobs SET status = 'running', started_at = coalesce(started_at, ?) "
          "WHERE sequence = ?")
        ->bind(1, to_ns(started_at))
        .bind(2, seq)
        .run();
    require_changed(db, id);
    Query q = db.query("SELECT iteration FROM checkpoints WHERE job = ?");
    q->bind(1, seq);
    cadence_[seq] = Cadence{q->step() ? to_size(q->integer(0)) : 0, SteadyClock::now()};
  }

  void mark_cancel_requested(std::string_view id) override {
    const std::lock_guard lock(write_mutex_);
    Database& db = *writer_;
    db.query("UPDATE jobs SET cancel_requested = 1 WHERE sequence = ?")
        ->bind(1, sequence_of(id))
        .run();
    require_changed(db, id);
  }

  void record_iteration(std::string_view id, const IterationUpdate& update,
                        const SwarmState& swarm) override {
    const std::lock_guard lock(write_mutex_);
    Database& db = *writer_;
    const std::int64_t seq = sequence_of(id);
    const std::size_t iteration = update.entry.iteration;
    auto cadence = cadence_.find(seq);
    if (cadence == cadence_.end()) {
      cadence = cadence_.emplace(seq, Cadence{0, SteadyClock::now()}).first;
    }
    const auto t = SteadyClock::now();
    const bool due = (options_.checkpoint_every > 0 &&
                      iteration >= cadence->second.iteration + options_.checkpoint_every) ||
                     (options_.checkpoint_seconds > 0.0 &&
                      std::chrono::duration<double>(t - cadence->second.time).count() >=
                          options_.checkpoint_seconds);

    Transaction tx(db);
    db.query("INSERT INTO history (job, iteration, entry) VALUES (?, ?, ?)")
        ->bind(1, seq)
        .bind(2, to_int(iteration))
        .bind(3, std::string_view(update.entry.json))
        .run();
    {
      Query q = db.query(
          "UPDATE jobs SET iteration = ?, iterations = ?, evaluations = ?, best_cost = ?, "
          "best_status = ?, best_gains = ?, run_seconds = ? WHERE sequence = ?");
      q->bind(1, to_int(update.progress.iteration))
          .bind(2, to_int(update.progress.iterations))
          .bind(3, to_int(update.progress.evaluations));
      bind_best(*q, 4, update.best);
      q->bind(7, update.elapsed_seconds).bind(8, seq).run();
    }
    require_changed(db, id);
    if (due) write_checkpoint(db, seq, swarm, update.best, update.elapsed_seconds);
    tx.commit();
    if (due) cadence->second = Cadence{swarm.iteration, t};
  }

  void finish(std::string_view id, const JobOutcome& outcome) override {
    const std::lock_guard lock(write_mutex_);
    Database& db = *writer_;
    const std::int64_t seq = sequence_of(id);
    Transaction tx(db);
    {
      Query q = db.query(
          "UPDATE jobs SET status = ?, error_code = ?, error_message = ?, stop_reason = ?, "
          "finished_at = ?, iteration = coalesce(?, iteration), "
          "iterations = coalesce(?, iterations), evaluations = coalesce(?, evaluations) "
          "WHERE sequence = ?");
      q->bind(1, to_string(outcome.status));
      if (outcome.error) {
        q->bind(2, std::string_view(outcome.error->code))
            .bind(3, std::string_view(outcome.error->message));
      } else {
        q->bind_null(2).bind_null(3);
      }
      q->bind(4, outcome.stop_reason).bind(5, to_ns(outcome.finished_at));
      if (outcome.progress) {
        q->bind(6, to_int(outcome.progress->iteration))
            .bind(7, to_int(outcome.progress->iterations))
            .bind(8, to_int(outcome.progress->evaluations));
      } else {
        q->bind_null(6).bind_null(7).bind_null(8);
      }
      q->bind(9, seq).run();
    }
    require_changed(db, id);
    if (outcome.best) {
      Query q = db.query(
          "UPDATE jobs SET best_cost = ?, best_status = ?, best_gains = ? WHERE sequence = ?");
      bind_best(*q, 1, outcome.best);
      q->bind(4, seq).run();
    }
    db.query("DELETE FROM results WHERE job = ?")->bind(1, seq).run();
    if (outcome.result) {
      db.query("INSERT INTO results (job, document) VALUES (?, ?)")
          ->bind(1, seq)
          .bind(2, std::string_view(dump(*outcome.result)))
          .run();
    }
    // A finished job needs no checkpoint.
    db.query("DELETE FROM checkpoints WHERE job = ?")->bind(1, seq).run();
    tx.commit();
    cadence_.erase(seq);
  }

  ResumePoint rewind(std::string_view id) override {
    const std::lock_guard lock(write_mutex_);
    Database& db = *writer_;
    const std::int64_t seq = sequence_of(id);
    Transaction tx(db);
    ResumePoint point;
    std::size_t evaluations = 0;
    std::optional<JobBest> best;
    {
      Query q = db.query(
          "SELECT iteration, evaluations, swarm, best_cost, best_status, best_gains, run_seconds "
          "FROM checkpoints WHERE job = ?");
      q->bind(1, seq);
      if (q->step()) {
        try {
          SwarmState s = wire::swarm_state_from_json(json::parse(q->text(2)));
          if (s.iteration == to_size(q->integer(0))) {
            evaluations = to_size(q->integer(1));
            point.elapsed_seconds = q->real(6);
            if (!q->is_null(5)) {
              best = JobBest{q->is_null(3) ? std::nan("") : q->real(3), q->text(4),
                             json::parse(q->text(5))};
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
      Query q = db.query(
          "SELECT iteration, entry FROM history WHERE job = ? AND iteration <= ? "
          "ORDER BY iteration");
      q->bind(1, seq).bind(2, to_int(kept));
      while (q->step()) point.history.push_back(HistoryEntry{to_size(q->integer(0)), q->text(1)});
    }
    if (point.history.size() != kept) {
      // The history does not reach the checkpoint (it always should): start afresh.
      point = ResumePoint{};
      evaluations = 0;
      best.reset();
    }
    const std::size_t from = point.swarm ? point.swarm->iteration : 0;
    db.query("DELETE FROM history WHERE job = ? AND iteration > ?")
        ->bind(1, seq)
        .bind(2, to_int(from))
        .run();
    if (!point.swarm) db.query("DELETE FROM checkpoints WHERE job = ?")->bind(1, seq).run();
    {
      Query q = db.query(
          "UPDATE jobs SET status = 'queued', iteration = ?, evaluations = ?, best_cost = ?, "
          "best_status = ?, best_gains = ?, run_seconds = ? WHERE sequence = ?");
      q->bind(1, to_int(from)).bind(2, to_int(evaluations));
      bind_best(*q, 3, best);
      q->bind(6, point.elapsed_seconds).bind(7, seq).run();
    }
    require_changed(db, id);
    tx.commit();
    return point;
  }

  void suspend(std::string_view id, const std::optional<SwarmState>& swarm) override {
    const std::lock_guard lock(write_mutex_);
    Database& db = *writer_;
    const std::int64_t seq = sequence_of(id);
    if (!swarm || swarm->iteration == 0) return;
    Transaction tx(db);
    std::optional<JobBest> best;
    std::size_t recorded = 0;
    double run_seconds = 0.0;
    {
      Query q = db.query(
          "SELECT iteration, best_cost, best_status, best_gains, run_seconds FROM jobs "
          "WHERE sequence = ?");
      q->bind(1, seq);
      if (!q->step()) throw std::logic_error("job store: no job " + std::string(id));
      recorded = to_size(q->integer(0));
      run_seconds = q->real(4);
      if (!q->is_null(3)) {
        best =
            JobBest{q->is_null(1) ? std::nan("") : q->real(1), q->text(2), json::parse(q->text(3))};
      }
    }
    // The swarm is the state after the last recorded iteration; anything else is not kept.
    if (recorded != swarm->iteration) return;
    write_checkpoint(db, seq, *swarm, best, run_seconds);
    tx.commit();
    cadence_.erase(seq);
  }

  bool purge(std::string_view id) override {
    const std::lock_guard lock(write_mutex_);
    Database& db = *writer_;
    const auto seq = job_sequence(id);
    if (!seq) return false;
    db.query(
          "DELETE FROM jobs WHERE sequence = ? AND status IN ('succeeded', 'failed', "
          "'cancelled')")
        ->bind(1, static_cast<std::int64_t>(*seq))
        .run();
    return db.changes() > 0;
  }

  std::size_t purge_finished_before(TimePoint cutoff) override {
    std::size_t total = 0;
    // In batches, so the write lock is never held for long.
    for (;;) {
      const std::lock_guard lock(write_mutex_);
      Database& db = *writer_;
      db.query(
            "DELETE FROM jobs WHERE sequence IN (SELECT sequence FROM jobs WHERE finished_at < ? "
            "AND status IN ('succeeded', 'failed', 'cancelled') LIMIT 256)")
          ->bind(1, to_ns(cutoff))
          .run();
      const int n = db.changes();
      total += static_cast<std::size_t>(n);
      if (n < 256) {
        if (total > 0) db.exec("PRAGMA incremental_vacuum");
        return total;
      }
    }
  }

  void probe_write() override {
    const std::lock_guard lock(write_mutex_);
    Database& db = *writer_;
    // Rewrites the header's application id with its own value: a committed transaction (a WAL
    // frame and its fsync) that changes nothing.
    Transaction tx(db);
    db.exec("PRAGMA application_id = " + std::to_string(detail::kApplicationId));
    tx.commit();
  }

  // --- reads (HTTP handlers, through the manager) ----------------------------------------------

  std::optional<JobSummary> find(std::string_view id) const override {
    const auto seq = job_sequence(id);
    if (!seq) return std::nullopt;
    return read([&](Database& db) -> std::optional<JobSummary> {
      Query q =
          db.query("SELECT " + std::string(kSummaryColumns) + " FROM jobs WHERE sequence = ?");
      q->bind(1, static_cast<std::int64_t>(*seq));
      if (!q->step()) return std::nullopt;
      return read_summary(*q);
    });
  }

  std::optional<JobSummary> find_by_idempotency_key(std::string_view key) const override {
    return read([&](Database& db) -> std::optional<JobSummary> {
      Query q = db.query("SELECT " + std::string(kSummaryColumns) +
                         " FROM jobs WHERE idempotency_key = ?");
      q->bind(1, key);
      if (!q->step()) return std::nullopt;
      return read_summary(*q);
    });
  }

  JobPage list(const JobQuery& query) const override {
    return read([&](Database& db) {
      Query q = db.query("SELECT " + std::string(kSummaryColumns) +
                         " FROM jobs WHERE (?1 IS NULL OR status = ?1) AND sequence < ?2 "
                         "ORDER BY sequence DESC LIMIT ?3");
      if (query.status) {
        q->bind(1, to_string(*query.status));
      } else {
        q->bind_null(1);
      }
      const std::uint64_t before = std::min<std::uint64_t>(
          query.before_sequence.value_or(UINT64_MAX), static_cast<std::uint64_t>(INT64_MAX));
      q->bind(2, static_cast<std::int64_t>(before)).bind(3, to_int(query.limit) + 1);
      JobPage page;
      while (q->step()) {
        if (page.jobs.size() == query.limit) {
          page.more = true;
          break;
        }
        page.jobs.push_back(read_summary(*q));
      }
      return page;
    });
  }

  JobCounts counts() const override {
    return read([&](Database& db) {
      JobCounts c;
      Query q = db.query("SELECT status, count(*) FROM jobs GROUP BY status");
      while (q->step()) {
        if (const auto s = job_status_from_string(q->text(0))) {
          c.by_status[static_cast<std::size_t>(*s)] = to_size(q->integer(1));
        }
      }
      return c;
    });
  }

  std::optional<std::vector<HistoryEntry>> history(std::string_view id,
                                                   std::size_t since) const override {
    const auto seq = job_sequence(id);
    if (!seq) return std::nullopt;
    return read([&](Database& db) -> std::optional<std::vector<HistoryEntry>> {
      // One read transaction: the job's existence and its entries are one snapshot.
      db.exec("BEGIN");
      struct End {
        Database& db;
        ~End() { sqlite3_exec(db.handle(), "COMMIT", nullptr, nullptr, nullptr); }
      } end{db};
      {
        Query q = db.query("SELECT 1 FROM jobs WHERE sequence = ?");
        q->bind(1, static_cast<std::int64_t>(*seq));
        if (!q->step()) return std::nullopt;
      }
      std::vector<HistoryEntry> out;
      Query q = db.query(
          "SELECT iteration, entry FROM history WHERE job = ? AND iteration > ? ORDER BY "
          "iteration");
      q->bind(1, static_cast<std::int64_t>(*seq))
          .bind(2, static_cast<std::int64_t>(std::min<std::size_t>(since, INT64_MAX)));
      while (q->step()) out.push_back(HistoryEntry{to_size(q->integer(0)), q->text(1)});
      return out;
    });
  }

  std::optional<std::string> result(std::string_view id) const override {
    const auto seq = job_sequence(id);
    if (!seq) return std::nullopt;
    return read([&](Database& db) -> std::optional<std::string> {
      Query q = db.query("SELECT document FROM results WHERE job = ?");
      q->bind(1, static_cast<std::int64_t>(*seq));
      if (!q->step()) return std::nullopt;
      return q->text(0);
    });
  }

  bool durable() const override { return options_.path != kInMemory; }

  std::vector<JobSummary> unfinished() const override {
    return read([&](Database& db) {
      std::vector<JobSummary> out;
      Query q = db.query("SELECT " + std::string(kSummaryColumns) +
                         " FROM jobs WHERE status IN ('queued', 'running') ORDER BY sequence");
      while (q->step()) out.push_back(read_summary(*q));
      return out;
    });
  }

 private:
  struct Cadence {
    std::size_t iteration = 0;  ///< of the last checkpoint
    SteadyClock::time_point time;
  };

  /// Runs `f` on a read connection of the pool (the writer's, under its lock, for an in-memory
  /// database).
  template <class F>
  auto read(F f) const -> std::invoke_result_t<F&, Database&> {
    if (readers_) return readers_->run(f);
    const std::lock_guard lock(write_mutex_);
    return f(*writer_);
  }

  void write_checkpoint(Database& db, std::int64_t seq, const SwarmState& swarm,
                        const std::optional<JobBest>& best, double run_seconds) {
    Query q = db.query(
        "INSERT OR REPLACE INTO checkpoints (job, iteration, evaluations, swarm, best_cost, "
        "best_status, best_gains, written_at, run_seconds) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?)");
    q->bind(1, seq)
        .bind(2, to_int(swarm.iteration))
        .bind(3, to_int(swarm.evaluations))
        .bind(4, std::string_view(dump(wire::to_json(swarm))));
    bind_best(*q, 5, best);
    q->bind(8, to_ns(std::chrono::system_clock::now())).bind(9, run_seconds).run();
  }

  static void require_changed(const Database& db, std::string_view id) {
    if (db.changes() == 0) throw std::logic_error("job store: no job " + std::string(id));
  }

  static void check_integrity(Database& db) {
    std::string problems;
    try {
      Statement s(db, "PRAGMA quick_check");
      while (s.step()) {
        const std::string line = s.text(0);
        if (line == "ok") continue;
        if (problems.size() < 400) problems += (problems.empty() ? "" : "; ") + line;
      }
    } catch (const StoreError& e) {
      if (e.kind() != StoreError::Kind::corrupt) throw;
      problems = e.what();
    }
    if (!problems.empty()) {
      throw StoreError(StoreError::Kind::corrupt,
                       "job database " + db.path() + " failed its integrity check (" + problems +
                           "); it was left untouched: restore a backup, or try `sqlite3 FILE "
                           ".recover`");
    }
  }

  void sweep() {
    const auto cutoff = std::chrono::system_clock::now() - options_.retention;
    try {
      purge_finished_before(cutoff);
    } catch (const StoreError&) {
      // Retention retries at the next sweep; a store that cannot write says so on every write.
    }
  }

  void sweeper_loop() {
    using namespace std::chrono;
    const auto period =
        std::clamp<seconds>(duration_cast<seconds>(options_.retention) / 10, seconds(1), hours(1));
    std::unique_lock lock(sweeper_mutex_);
    while (!sweeper_wake_.wait_for(lock, period, [&] { return stopping_; })) {
      lock.unlock();
      sweep();
      lock.lock();
    }
  }

  SqliteStoreOptions options_;
  std::unique_ptr<LockFile> lock_;
  mutable std::mutex write_mutex_;
  std::unique_ptr<Database> writer_;
  std::unique_ptr<ReaderPool> readers_;  // null for ":memory:"
  std::map<std::int64_t, Cadence> cadence_;

  std::mutex sweeper_mutex_;
  std::condition_variable sweeper_wake_;
  bool stopping_ = false;
  std::thread sweeper_;
};

}  // namespace

void validate(const SqliteStoreOptions& options) {
  if (options.path.empty()) throw std::invalid_argument("db: empty path");
  if (options.checkpoint_every == 0 && !(options.checkpoint_seconds > 0.0)) {
    throw std::invalid_argument(
        "checkpoint-every 0 needs checkpoint-seconds > 0 (otherwise no checkpoint is ever "
        "written)");
  }
  if (!(options.checkpoint_seconds >= 0.0) || !std::isfinite(options.checkpoint_seconds)) {
    throw std::invalid_argument("checkpoint-seconds: must be a finite number >= 0");
  }
  if (options.retention.count() < 0) throw std::invalid_argument("retention: must be >= 0");
}

std::unique_ptr<JobStore> open_sqlite_job_store(const SqliteStoreOptions& options) {
  return std::make_unique<SqliteJobStore>(options);
}

int sqlite_schema_version() {
  return detail::migrations().back().version;
}

}  // namespace ehatune::server
