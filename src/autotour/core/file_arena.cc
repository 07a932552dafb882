#include "autotour/core/file_arena.h"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/statvfs.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <limits>
#include <vector>

#include "autotour/core/error.h"

namespace autotour {
namespace {

std::string Mib(std::uint64_t bytes) {
  char b[32];
  std::snprintf(b, sizeof(b), "%.0f MiB", static_cast<double>(bytes) / (1024.0 * 1024.0));
  return b;
}

}  // namespace

FileArena::FileArena(std::string directory, std::size_t min_bytes)
    : directory_(std::move(directory)), min_bytes_(min_bytes) {}

FileArena::~FileArena() = default;

int FileArena::OpenTemporary() const {
#ifdef O_TMPFILE
  const int fd = ::open(directory_.c_str(), O_TMPFILE | O_RDWR | O_CLOEXEC, 0600);
  if (fd >= 0) return fd;
  // ENOENT / ENOTDIR / EACCES / EROFS are the directory's fault and mkstemp would say the same;
  // EOPNOTSUPP / EISDIR / EINVAL mean a filesystem (or kernel) without O_TMPFILE.
  if (errno != EOPNOTSUPP && errno != EISDIR && errno != EINVAL) return -1;
#endif
  std::string name = directory_ + "/.autotour-arena-XXXXXX";
  std::vector<char> buf(name.begin(), name.end());
  buf.push_back('\0');
  const int fd2 = ::mkostemp(buf.data(), O_CLOEXEC);
  if (fd2 < 0) return -1;
  ::unlink(buf.data());  // nameless from now on: gone with its last mapping
  return fd2;
}

void* FileArena::Allocate(std::size_t bytes) {
  AT_CHECK(bytes > 0);
  const int fd = OpenTemporary();
  if (fd < 0) {
    throw InputError(std::string("cannot create a temporary file for ") + Mib(bytes) +
                         " of points: " + std::strerror(errno),
                     directory_);
  }
  // posix_fallocate returns the error (it does not set errno). Beyond `ulimit -f` it fails with
  // EFBIG (the SIGXFSZ that comes with it kills a process that does not ignore it).
  const int err = ::posix_fallocate(fd, 0, static_cast<off_t>(bytes));
  if (err != 0) {
    ::close(fd);
    throw InputError("cannot reserve " + Mib(bytes) + " of disk space for the points (" +
                         Mib(FreeBytes()) + " free): " + std::strerror(err),
                     directory_);
  }
  void* p = ::mmap(nullptr, bytes, PROT_READ | PROT_WRITE, MAP_SHARED, fd, 0);
  const int map_err = errno;
  ::close(fd);  // the mapping keeps the file
  if (p == MAP_FAILED) {
    throw InputError(
        "cannot map " + Mib(bytes) + " of points in a temporary file: " + std::strerror(map_err),
        directory_);
  }
  const std::uint64_t now = in_use_ += bytes;
  std::uint64_t peak = peak_.load();
  while (now > peak && !peak_.compare_exchange_weak(peak, now)) {
  }
  return p;
}

void FileArena::Deallocate(void* block, std::size_t bytes) noexcept {
  if (block == nullptr) return;
  ::munmap(block, bytes);
  in_use_ -= bytes;
}

bool FileArena::Usable(std::string* why) const {
  const int fd = OpenTemporary();
  if (fd < 0) {
    if (why != nullptr)
      *why = std::string("cannot create a temporary file in ") + directory_ + ": " +
             std::strerror(errno);
    return false;
  }
  ::close(fd);
  return true;
}

std::uint64_t FileArena::FreeBytes() const {
  struct statvfs st {};
  if (::statvfs(directory_.c_str(), &st) != 0) return std::numeric_limits<std::uint64_t>::max();
  return static_cast<std::uint64_t>(st.f_bavail) * st.f_frsize;
}

}  // namespace autotour
