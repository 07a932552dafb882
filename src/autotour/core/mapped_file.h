#pragma once

// Read-only view of a whole file: memory-mapped (MAP_POPULATE, so the kernel faults the pages in
// bulk instead of one by one while we parse). Empty files give an empty span without mapping.

#include <cstddef>
#include <cstdint>
#include <span>
#include <string>

namespace autotour {

class MappedFile {
 public:
  // Throws InputError when the path is missing, a directory, or unreadable.
  explicit MappedFile(const std::string& path);
  ~MappedFile();
  MappedFile(const MappedFile&) = delete;
  MappedFile& operator=(const MappedFile&) = delete;
  MappedFile(MappedFile&& other) noexcept;
  MappedFile& operator=(MappedFile&& other) noexcept;

  std::span<const std::uint8_t> bytes() const { return {data_, size_}; }
  const char* chars() const { return reinterpret_cast<const char*>(data_); }
  std::size_t size() const { return size_; }
  const std::string& path() const { return path_; }

 private:
  void Release();
  std::string path_;
  const std::uint8_t* data_ = nullptr;
  std::size_t size_ = 0;
};

// Throws InputError unless `path` names an existing regular file (or a readable device/pipe-free
// file); used before any parsing so that the error names the real problem.
void CheckReadableFile(const std::string& path);

}  // namespace autotour
