#pragma once
/// @file job_leases.hpp
/// Jobs shared by several replicas of `ehatune serve` (postgres_job_store.hpp): the queue lives
/// in the store, and a replica runs a job only while it holds the job's lease.
///
/// Lease. Claiming a job (JobStore order: a running job whose lease ran out first, then queued
/// ones in submission order, `FOR UPDATE SKIP LOCKED`) makes this replica its owner until
/// `expires_at = now + lease` (database clock) and bumps the job's lease generation. Every write
/// of a claimed job is fenced by that generation and by the lease still being in force; a write
/// that finds neither (another replica took the job, or the lease ran out while this replica was
/// paused or cut off) changes nothing and throws LeaseLost. The replica's LeaseKeeper renews all
/// its leases every lease/3; a lease it could not renew for a whole lease period (by its own
/// clock, measured from the renewal it last sent) is given up locally before the database gives
/// it to another replica.

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <mutex>
#include <optional>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "ehatune/server/job_store.hpp"

namespace ehatune::server {

/// A write of a claimed job found that this replica no longer holds its lease: nothing was
/// written, and the replica must stop running the job.
class LeaseLost : public std::runtime_error {
 public:
  explicit LeaseLost(const std::string& id)
      : std::runtime_error("the lease of " + id + " was lost: another replica runs it"), id_(id) {}
  [[nodiscard]] const std::string& id() const { return id_; }

 private:
  std::string id_;
};

/// An insert found its idempotency key already used (by another replica, a moment before).
class IdempotencyKeyTaken : public std::runtime_error {
 public:
  explicit IdempotencyKeyTaken(JobSummary existing)
      : std::runtime_error("idempotency key already used by " + existing.id),
        existing_(std::move(existing)) {}
  [[nodiscard]] const JobSummary& existing() const { return existing_; }

 private:
  JobSummary existing_;
};

/// A job this replica claimed, ready to run.
struct ClaimedJob {
  JobSummary job;      ///< as stored, after the rewind to its checkpoint
  ResumePoint resume;  ///< its last checkpoint (none: it starts afresh)
  std::uint64_t generation = 0;
};

/// What a round of lease renewals found.
struct LeaseRenewal {
  std::vector<std::string> lost;              ///< held jobs whose lease is gone
  std::vector<std::string> cancel_requested;  ///< held jobs someone asked to cancel
};

/// What a cancel request for a job not running here did.
enum class RemoteCancel { not_found, cancelled, requested, already_finished };

/// What another replica changed, as the store learns it (LISTEN/NOTIFY or polling).
enum class StoreEvent {
  queued,    ///< a job can be claimed (submitted, released)
  progress,  ///< a job recorded an iteration or started
  cancel,    ///< a job's cancellation was asked
  finished,  ///< a job ended
  unknown,   ///< notifications are not available: anything may have changed
};

/// A job store several replicas share.
class SharedJobStore : public JobStore {
 public:
  /// This replica's id (`replica-id`), stored as the owner of its leases.
  [[nodiscard]] virtual const std::string& replica_id() const = 0;
  [[nodiscard]] virtual std::chrono::milliseconds lease_duration() const = 0;
  /// Claims the next job (see Lease) and rewinds it to its last checkpoint; nullopt when there
  /// is none. Throws StoreError.
  virtual std::optional<ClaimedJob> claim() = 0;
  /// Renews every lease this replica holds. Throws StoreError (nothing renewed).
  virtual LeaseRenewal renew_leases() = 0;
  /// Held jobs whose lease this replica could not renew for a whole lease period; they are
  /// given up (every further write of them is refused) until release().
  virtual std::vector<std::string> overdue_leases() = 0;
  /// Gives a held lease back (so another replica may claim the job at once) and forgets it;
  /// never throws (a lease it cannot give back runs out by itself).
  virtual void release(std::string_view id) noexcept = 0;
  /// Cancels a job this replica does not run: a queued one ends cancelled, a running one is
  /// asked to stop (its replica learns it within one heartbeat). Throws StoreError.
  virtual RemoteCancel request_cancel(std::string_view id) = 0;
  /// Jobs waiting in the shared queue.
  [[nodiscard]] virtual std::size_t queued_count() const = 0;
  /// Called (from the store's listener thread) for every change another replica makes.
  virtual void set_listener(std::function<void(StoreEvent, const std::string& id)> listener) = 0;
  [[nodiscard]] virtual std::uint64_t lease_renewals() const = 0;
  [[nodiscard]] virtual std::size_t leases_held() const = 0;
};

/// The heartbeat of a replica: every lease/3 a probe write (through `probe`, so the store's
/// health and /readyz follow the database) and a renewal of the leases, whose findings go to
/// `on_renewal`; after a failed renewal, the overdue leases go there as lost.
class LeaseKeeper {
 public:
  LeaseKeeper(SharedJobStore& store, std::function<void()> probe,
              std::function<void(const LeaseRenewal&)> on_renewal);
  ~LeaseKeeper();
  LeaseKeeper(const LeaseKeeper&) = delete;
  LeaseKeeper& operator=(const LeaseKeeper&) = delete;
  /// Stops the heartbeat (idempotent); leases still held then run out by themselves.
  void stop();

 private:
  void loop();

  SharedJobStore& store_;
  std::function<void()> probe_;
  std::function<void(const LeaseRenewal&)> on_renewal_;
  std::mutex mutex_;
  std::condition_variable wake_;
  bool stopping_ = false;
  std::thread thread_;
};

}  // namespace ehatune::server
