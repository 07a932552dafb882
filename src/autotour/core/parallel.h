#pragma once

// A minimal fork-join loop: splits [0, n) into `threads` contiguous chunks (deterministic
// boundaries) and runs fn(begin, end, chunk_index) on each, the last chunk on the calling thread.
// Exceptions thrown by any chunk are rethrown (the first one) after all chunks have finished.

#include <algorithm>
#include <cstddef>
#include <exception>
#include <thread>
#include <vector>

namespace autotour {

// Threads used when an option says 0 ("auto"): the hardware concurrency, at least 1.
inline int DefaultThreadCount() {
  return std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
}

template <typename Fn>
void ParallelChunks(std::size_t n, int threads, Fn&& fn) {
  threads = std::max(1, threads);
  if (threads == 1 || n < 2) {
    fn(std::size_t{0}, n, 0);
    return;
  }
  const auto t = static_cast<std::size_t>(threads);
  std::vector<std::exception_ptr> errors(t);
  std::vector<std::thread> workers;
  workers.reserve(t - 1);
  auto run = [&](std::size_t c) {
    const std::size_t begin = n * c / t, end = n * (c + 1) / t;
    try {
      fn(begin, end, static_cast<int>(c));
    } catch (...) {
      errors[c] = std::current_exception();
    }
  };
  for (std::size_t c = 0; c + 1 < t; ++c) workers.emplace_back(run, c);
  run(t - 1);
  for (auto& w : workers) w.join();
  for (auto& e : errors) {
    if (e) std::rethrow_exception(e);
  }
}

}  // namespace autotour
