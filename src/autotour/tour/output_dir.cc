#include "autotour/tour/output_dir.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <system_error>

#include "autotour/core/error.h"

namespace autotour::tour {
namespace fs = std::filesystem;
namespace {

std::string Errno() { return std::strerror(errno); }

// Writes all of `bytes` to fd, retrying on EINTR and short writes; false on failure (errno set).
bool WriteAll(int fd, std::string_view bytes) {
  while (!bytes.empty()) {
    const ssize_t n = ::write(fd, bytes.data(), bytes.size());
    if (n < 0) {
      if (errno == EINTR) continue;
      return false;
    }
    bytes.remove_prefix(static_cast<std::size_t>(n));
  }
  return true;
}

// fsync of a directory, so that a rename inside it survives a crash of the machine. Best effort:
// some file systems refuse to open or sync directories.
void SyncDirectory(const fs::path& dir) {
  const int fd = ::open(dir.empty() ? "." : dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) return;
  ::fsync(fd);
  ::close(fd);
}

}  // namespace

std::vector<std::string> OwnedEntries() {
  std::vector<std::string> names;
  for (std::string_view n : {kTrajectoryFile, kMetricsFile, kDiagnosticsFile, kSummaryFile,
                             kFramesDir, kVideoFile, kReportFile, kTempFramesDir, kStateFile}) {
    names.emplace_back(n);
    names.push_back(std::string(n) + ".tmp");
  }
  return names;
}

void CheckOutputDir(const std::string& dir, bool force) {
  std::error_code ec;
  const fs::file_status status = fs::status(dir, ec);
  if (!fs::exists(status)) return;
  if (!fs::is_directory(status)) throw InputError("output path exists and is not a directory", dir);
  const bool empty = fs::is_empty(dir, ec);
  if (ec) throw InputError("cannot read the output directory: " + ec.message(), dir);
  if (!empty && !force) {
    throw InputError("output directory is not empty (use --force to replace its tour files)", dir);
  }
}

void PrepareOutputDir(const std::string& dir, bool force) {
  CheckOutputDir(dir, force);
  std::error_code ec;
  if (fs::exists(dir, ec)) {
    if (!fs::is_empty(dir, ec)) {
      for (const std::string& name : OwnedEntries()) {
        fs::remove_all(fs::path(dir) / name, ec);
        if (ec) throw InputError("cannot remove " + name + ": " + ec.message(), dir);
      }
    }
  } else {
    fs::create_directories(dir, ec);
    if (ec) throw InputError("cannot create the output directory: " + ec.message(), dir);
  }
  if (::access(dir.c_str(), W_OK) != 0) throw InputError("output directory is not writable", dir);
}

void RenameDurably(const std::string& from, const std::string& to) {
  if (std::rename(from.c_str(), to.c_str()) != 0) {
    const std::string why = Errno();
    std::remove(from.c_str());
    throw InputError("cannot rename " + from + ": " + why, to);
  }
  SyncDirectory(fs::path(to).parent_path());
}

void WriteFileAtomic(const std::string& path, std::string_view bytes, bool sync) {
  const std::string tmp = path + ".tmp";
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) throw InputError("cannot write: " + Errno(), path);
  const bool ok = WriteAll(fd, bytes) && (!sync || ::fsync(fd) == 0);
  const std::string why = ok ? std::string() : Errno();
  if (::close(fd) != 0 || !ok) {
    std::remove(tmp.c_str());
    throw InputError("write failed: " + (why.empty() ? Errno() : why), path);
  }
  if (sync) {
    RenameDurably(tmp, path);
  } else if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    const std::string rename_error = Errno();
    std::remove(tmp.c_str());
    throw InputError("cannot rename " + tmp + ": " + rename_error, path);
  }
}

int TruncateToLines(const std::string& path, std::int64_t lines) {
  const int fd = ::open(path.c_str(), O_RDWR | O_CLOEXEC);
  if (fd < 0) throw InputError("cannot open: " + Errno(), path);
  std::int64_t seen = 0;
  off_t offset = 0, cut = lines == 0 ? 0 : -1;
  char buffer[1 << 16];
  ssize_t n = 0;
  while (cut < 0 && (n = ::read(fd, buffer, sizeof(buffer))) > 0) {
    for (ssize_t i = 0; i < n; ++i) {
      if (buffer[i] == '\n' && ++seen == lines) {
        cut = offset + i + 1;
        break;
      }
    }
    offset += n;
  }
  if (cut < 0) {
    ::close(fd);
    throw InputError("has " + std::to_string(seen) + " whole lines, fewer than the checkpoint's " +
                         std::to_string(lines),
                     path);
  }
  int removed = 0;
  if (::lseek(fd, cut, SEEK_SET) >= 0) {
    bool partial = false;
    while ((n = ::read(fd, buffer, sizeof(buffer))) > 0) {
      for (ssize_t i = 0; i < n; ++i) {
        if (buffer[i] == '\n') {
          ++removed;
          partial = false;
        } else {
          partial = true;
        }
      }
    }
    removed += partial;
  }
  const bool ok = ::ftruncate(fd, cut) == 0;
  const std::string why = ok ? std::string() : Errno();
  ::close(fd);
  if (!ok) throw InputError("cannot truncate: " + why, path);
  return removed;
}

LineFile::LineFile(const std::string& path, bool append) : path_(path) {
  fd_ = ::open(path.c_str(), O_WRONLY | O_CREAT | (append ? 0 : O_TRUNC) | O_APPEND | O_CLOEXEC,
               0644);
  if (fd_ < 0) throw InputError("cannot write: " + Errno(), path);
}

LineFile::~LineFile() {
  if (fd_ >= 0) ::close(fd_);
}

LineFile::LineFile(LineFile&& other) noexcept : fd_(other.fd_), path_(std::move(other.path_)) {
  other.fd_ = -1;
}

LineFile& LineFile::operator=(LineFile&& other) noexcept {
  if (this != &other) {
    if (fd_ >= 0) ::close(fd_);
    fd_ = other.fd_;
    path_ = std::move(other.path_);
    other.fd_ = -1;
  }
  return *this;
}

void LineFile::Append(std::string_view lines) {
  AT_CHECK_MSG(fd_ >= 0, "append to a closed LineFile");
  AT_CHECK_MSG(!lines.empty() && lines.back() == '\n', "LineFile::Append takes whole lines");
  if (!WriteAll(fd_, lines)) throw InputError("write failed: " + Errno(), path_);
}

}  // namespace autotour::tour
