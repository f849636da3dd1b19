// Two tasks side by side: the one piece of threading the learning core uses (TD3's twin
// critics update in parallel, agent.threads). The tasks themselves are pure and touch disjoint
// data, so the result is the same bits with one thread or two; this class only decides where
// the second task runs. With one thread both run on the caller, in order (a, then b).
#pragma once

#include <condition_variable>
#include <exception>
#include <memory>
#include <mutex>
#include <thread>
#include <type_traits>

namespace skyforge {

// A non-owning reference to a callable `void()` (no allocation, unlike std::function). The
// callable must outlive the call it is passed to (a lambda written in the call does).
class TaskRef {
 public:
  template <class F, class = std::enable_if_t<!std::is_same_v<std::decay_t<F>, TaskRef>>>
  TaskRef(F&& f)  // NOLINT(google-explicit-constructor)
      : obj_(const_cast<void*>(static_cast<const void*>(std::addressof(f)))),
        call_([](void* o) { (*static_cast<std::remove_reference_t<F>*>(o))(); }) {}
  void operator()() const { call_(obj_); }

 private:
  void* obj_;
  void (*call_)(void*);
};

class TaskPair {
 public:
  // threads: 1 (no worker) or 2 (b runs on a worker thread started here).
  explicit TaskPair(int threads);
  ~TaskPair();
  TaskPair(const TaskPair&) = delete;
  TaskPair& operator=(const TaskPair&) = delete;

  int threads() const { return worker_.joinable() ? 2 : 1; }
  // Runs a and b and returns when both are done; an exception from either is rethrown here
  // (a's first).
  void run(TaskRef a, TaskRef b);

 private:
  void loop();

  std::thread worker_;
  std::mutex mu_;
  std::condition_variable cv_;
  const TaskRef* job_ = nullptr;
  bool done_ = true, stop_ = false;
  std::exception_ptr error_;
};

}  // namespace skyforge
