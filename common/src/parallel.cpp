#include "skyforge/common/parallel.h"

#include <stdexcept>
#include <string>

namespace skyforge {

TaskPair::TaskPair(int threads) {
  if (threads < 1 || threads > 2) throw std::invalid_argument("TaskPair: threads must be 1 or 2, got " + std::to_string(threads));
  if (threads == 2) worker_ = std::thread([this] { loop(); });
}

TaskPair::~TaskPair() {
  if (!worker_.joinable()) return;
  {
    std::lock_guard<std::mutex> lock(mu_);
    stop_ = true;
  }
  cv_.notify_all();
  worker_.join();
}

void TaskPair::loop() {
  std::unique_lock<std::mutex> lock(mu_);
  for (;;) {
    cv_.wait(lock, [this] { return stop_ || job_ != nullptr; });
    if (stop_) return;
    const TaskRef* job = job_;
    lock.unlock();
    std::exception_ptr err;
    try {
      (*job)();
    } catch (...) {
      err = std::current_exception();
    }
    lock.lock();
    job_ = nullptr;
    error_ = err;
    done_ = true;
    cv_.notify_all();
  }
}

void TaskPair::run(TaskRef a, TaskRef b) {
  if (!worker_.joinable()) {
    a();
    b();
    return;
  }
  {
    std::lock_guard<std::mutex> lock(mu_);
    job_ = &b;
    done_ = false;
    error_ = nullptr;
  }
  cv_.notify_all();
  std::exception_ptr err_a;
  try {
    a();
  } catch (...) {
    err_a = std::current_exception();
  }
  std::exception_ptr err_b;
  {
    std::unique_lock<std::mutex> lock(mu_);
    cv_.wait(lock, [this] { return done_; });
    err_b = error_;
    error_ = nullptr;
  }
  if (err_a) std::rethrow_exception(err_a);
  if (err_b) std::rethrow_exception(err_b);
}

}  // namespace skyforge
