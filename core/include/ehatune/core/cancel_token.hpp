#pragma once
/// @file cancel_token.hpp
/// A shared flag a caller raises to stop a running computation at its next check.

#include <atomic>
#include <memory>

namespace ehatune {

/// Copies share one flag. Default-constructed tokens are live (never cancelled unless asked).
class CancelToken {
 public:
  CancelToken() : flag_(std::make_shared<std::atomic<bool>>(false)) {}
  void cancel() const { flag_->store(true, std::memory_order_relaxed); }
  [[nodiscard]] bool cancelled() const { return flag_->load(std::memory_order_relaxed); }

 private:
  std::shared_ptr<std::atomic<bool>> flag_;
};

}  // namespace ehatune
