#pragma once

// Writes the tour's PNG frames on a background thread, so that PNG compression (about 8 ms for a
// 320x240 frame, a third of a control step on the sample room) overlaps the control loop instead
// of adding to it. Each frame is written by io::WritePng ("<path>.tmp", then renamed), so a frame
// file that exists is complete even if the process is killed.

#include <condition_variable>
#include <cstdint>
#include <deque>
#include <exception>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

namespace autotour::tour {

// A single-thread PNG writer with a bounded queue.
class FrameWriter {
 public:
  // Push blocks while `capacity` frames wait (>= 1).
  explicit FrameWriter(int capacity = 8);
  // Writes what is queued, then stops the thread. Errors not yet reported are dropped.
  ~FrameWriter();
  FrameWriter(const FrameWriter&) = delete;
  FrameWriter& operator=(const FrameWriter&) = delete;

  // Queues an 8-bit RGB image (row-major, top row first) for `path`. Throws the InputError of an
  // earlier write that failed (disk full, folder removed), once.
  void Push(std::string path, int width, int height, std::vector<std::uint8_t> rgb);

  // Waits until every queued frame is written; throws the first error of a failed write.
  void Flush();

  // Frames written so far.
  int written() const;

 private:
  struct Job {
    std::string path;
    int width = 0, height = 0;
    std::vector<std::uint8_t> rgb;
  };
  void Loop();
  void RethrowLocked(std::unique_lock<std::mutex>& lock);

  const std::size_t capacity_;
  mutable std::mutex mutex_;
  std::condition_variable changed_;
  std::deque<Job> queue_;
  bool busy_ = false;  // the thread is writing a job taken off the queue
  bool stop_ = false;
  int written_ = 0;
  std::exception_ptr error_;
  std::thread thread_;  // last: started after the other members are ready
};

}  // namespace autotour::tour
