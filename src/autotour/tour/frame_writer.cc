#include "autotour/tour/frame_writer.h"

#include "autotour/core/error.h"
#include "autotour/io/image_io.h"

namespace autotour::tour {

FrameWriter::FrameWriter(int capacity)
    : capacity_(static_cast<std::size_t>(std::max(capacity, 1))), thread_([this] { Loop(); }) {}

FrameWriter::~FrameWriter() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  changed_.notify_all();
  thread_.join();
}

void FrameWriter::RethrowLocked(std::unique_lock<std::mutex>& lock) {
  if (!error_) return;
  std::exception_ptr error = error_;
  error_ = nullptr;
  lock.unlock();
  std::rethrow_exception(error);
}

void FrameWriter::Push(std::string path, int width, int height, std::vector<std::uint8_t> rgb) {
  AT_CHECK(rgb.size() >= static_cast<std::size_t>(width) * height * 3);
  std::unique_lock<std::mutex> lock(mutex_);
  RethrowLocked(lock);
  changed_.wait(lock, [&] { return queue_.size() < capacity_ || error_; });
  RethrowLocked(lock);
  queue_.push_back({std::move(path), width, height, std::move(rgb)});
  lock.unlock();
  changed_.notify_all();
}

void FrameWriter::Flush() {
  std::unique_lock<std::mutex> lock(mutex_);
  changed_.wait(lock, [&] { return (queue_.empty() && !busy_) || error_; });
  RethrowLocked(lock);
}

int FrameWriter::written() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return written_;
}

void FrameWriter::Loop() {
  std::unique_lock<std::mutex> lock(mutex_);
  while (true) {
    changed_.wait(lock, [&] { return !queue_.empty() || stop_; });
    if (queue_.empty()) return;  // stop_ and nothing left
    Job job = std::move(queue_.front());
    queue_.pop_front();
    busy_ = true;
    lock.unlock();
    changed_.notify_all();  // room in the queue
    std::exception_ptr error;
    try {
      io::WritePng(job.path, job.width, job.height, 3, job.rgb.data());
    } catch (...) {
      error = std::current_exception();
    }
    lock.lock();
    busy_ = false;
    if (error) {
      if (!error_) error_ = error;
    } else {
      ++written_;
    }
    changed_.notify_all();
  }
}

}  // namespace autotour::tour
