#pragma once

// Big arrays in file-backed memory, so that a scan larger than the RAM can still be read and
// built into its LOD octree (docs/lod.md, "Memory").
//
// A FileArena hands out blocks that are MAP_SHARED mappings of unlinked temporary files in one
// directory. Their pages are page cache, not anonymous memory: the kernel writes them back to the
// file and drops them under memory pressure (no swap needed), and `ulimit -d` (RLIMIT_DATA, which
// limits private writable memory) does not count them. The file of a block has no name (O_TMPFILE,
// or mkstemp + unlink where the filesystem lacks it), so it disappears with its mapping, even if
// the process is killed. Its space is reserved with posix_fallocate before the mapping is touched:
// a full disk is an InputError naming the size and the directory, never a SIGBUS.
//
// FileArenaAllocator<T> is the allocator of such arrays (cloud/point_cloud.h's PointVector): with
// a null arena (the default) it is the ordinary heap; with an arena, blocks of at least the
// arena's min_bytes() go to it and smaller ones to the heap. Elements are default-initialised on
// resize() (trivial types stay uninitialised: readers do not pay for zero-filling memory they
// overwrite).

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <new>
#include <string>
#include <type_traits>
#include <utility>

namespace autotour {

class FileArena {
 public:
  static constexpr std::size_t kDefaultMinBytes = std::size_t{64} << 20;

  // Blocks of at least `min_bytes` go into temporary files in `directory` (which must exist;
  // nothing is created before the first Allocate).
  explicit FileArena(std::string directory, std::size_t min_bytes = kDefaultMinBytes);
  ~FileArena();
  FileArena(const FileArena&) = delete;
  FileArena& operator=(const FileArena&) = delete;

  // Whether a block of `bytes` goes to the arena (the allocator's rule, for allocate and
  // deallocate alike).
  bool Takes(std::size_t bytes) const { return bytes > 0 && bytes >= min_bytes_; }

  // A zero-filled, page-aligned block of `bytes` (> 0) backed by its own unlinked file. Throws
  // InputError (where = the directory) when the file cannot be created, its space cannot be
  // reserved (disk full, file-size limit) or it cannot be mapped.
  void* Allocate(std::size_t bytes);
  // Unmaps a block returned by Allocate(bytes); its file goes with it.
  void Deallocate(void* block, std::size_t bytes) noexcept;

  // Whether a temporary file can be created in the directory (false with the reason in *why).
  bool Usable(std::string* why) const;
  // Free bytes of the directory's filesystem for this user (statvfs), UINT64_MAX if unknown.
  std::uint64_t FreeBytes() const;

  const std::string& directory() const { return directory_; }
  std::size_t min_bytes() const { return min_bytes_; }
  // Bytes in blocks now, and the most at any time (for benchmarks and tests).
  std::uint64_t bytes_in_use() const { return in_use_.load(); }
  std::uint64_t peak_bytes() const { return peak_.load(); }

 private:
  // An fd of a new unlinked file in the directory, or -1 with errno set.
  int OpenTemporary() const;

  std::string directory_;
  std::size_t min_bytes_;
  std::atomic<std::uint64_t> in_use_{0};
  std::atomic<std::uint64_t> peak_{0};
};

template <typename T>
class FileArenaAllocator {
 public:
  using value_type = T;
  // Moves keep the allocator (the array stays in its file); copies of a container go to the heap
  // (select_on_container_copy_construction): a copy is a working copy, not the scan.
  using propagate_on_container_move_assignment = std::true_type;
  using propagate_on_container_swap = std::true_type;
  using propagate_on_container_copy_assignment = std::false_type;
  using is_always_equal = std::false_type;
  template <typename U>
  struct rebind {
    using other = FileArenaAllocator<U>;
  };

  FileArenaAllocator() noexcept = default;
  explicit FileArenaAllocator(std::shared_ptr<FileArena> arena) noexcept
      : arena_(std::move(arena)) {}
  template <typename U>
  FileArenaAllocator(const FileArenaAllocator<U>& other) noexcept : arena_(other.arena()) {}

  T* allocate(std::size_t n) {
    if (n > std::size_t(-1) / sizeof(T)) throw std::bad_array_new_length();
    const std::size_t bytes = n * sizeof(T);
    if (arena_ && arena_->Takes(bytes)) return static_cast<T*>(arena_->Allocate(bytes));
    return std::allocator<T>().allocate(n);
  }
  void deallocate(T* p, std::size_t n) noexcept {
    const std::size_t bytes = n * sizeof(T);
    if (arena_ && arena_->Takes(bytes)) {
      arena_->Deallocate(p, bytes);
    } else {
      std::allocator<T>().deallocate(p, n);
    }
  }

  template <typename U>
  void construct(U* p) noexcept(std::is_nothrow_default_constructible_v<U>) {
    ::new (static_cast<void*>(p)) U;
  }
  template <typename U, typename... Args>
  void construct(U* p, Args&&... args) {
    ::new (static_cast<void*>(p)) U(std::forward<Args>(args)...);
  }

  FileArenaAllocator select_on_container_copy_construction() const noexcept { return {}; }

  const std::shared_ptr<FileArena>& arena() const noexcept { return arena_; }

  template <typename U>
  bool operator==(const FileArenaAllocator<U>& other) const noexcept {
    return arena_ == other.arena();
  }

 private:
  std::shared_ptr<FileArena> arena_;
};

}  // namespace autotour
