#include "autotour/core/file_arena.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sys/resource.h>

#include <csignal>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "autotour/core/error.h"
#include "tests/test_utils.h"

namespace autotour {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

struct Rec {
  std::uint64_t a, b;
};
using RecVector = std::vector<Rec, FileArenaAllocator<Rec>>;

// The permissions field ("rw-s") of the /proc/self/maps line whose range holds `p`, or "".
std::string MappingPermissions(const void* p) {
  std::ifstream maps("/proc/self/maps");
  std::string line;
  const auto at = reinterpret_cast<std::uintptr_t>(p);
  while (std::getline(maps, line)) {
    unsigned long long lo = 0, hi = 0;
    char perms[8] = {};
    if (std::sscanf(line.c_str(), "%llx-%llx %7s", &lo, &hi, perms) == 3 && at >= lo && at < hi)
      return perms;
  }
  return "";
}

std::size_t EntriesIn(const std::string& dir) {
  return static_cast<std::size_t>(
      std::distance(fs::directory_iterator(dir), fs::directory_iterator()));
}

TEST(FileArena, BigBlocksAreSharedFileMappingsThatHoldTheirData) {
  const std::string dir = testing::MakeTempDir();
  auto arena = std::make_shared<FileArena>(dir, std::size_t{1} << 20);
  {
    RecVector v{FileArenaAllocator<Rec>(arena)};
    v.resize(200000);  // 3.2 MB >= 1 MiB
    EXPECT_EQ(arena->bytes_in_use(), v.capacity() * sizeof(Rec));
    EXPECT_EQ(MappingPermissions(v.data()), "rw-s");  // shared: file-backed, not anonymous
    for (std::size_t i = 0; i < v.size(); ++i) v[i] = Rec{i, ~i};
    v.push_back(Rec{7, 8});  // grows into a second block, the first one freed
    EXPECT_EQ(arena->bytes_in_use(), v.capacity() * sizeof(Rec));
    bool same = true;
    for (std::size_t i = 0; i < 200000; ++i) same = same && v[i].a == i && v[i].b == ~i;
    EXPECT_TRUE(same);
    EXPECT_EQ(v.back().a, 7u);
    EXPECT_EQ(EntriesIn(dir), 0u);  // the files have no name
  }
  EXPECT_EQ(arena->bytes_in_use(), 0u);
  EXPECT_GE(arena->peak_bytes(), 2 * 200000 * sizeof(Rec));  // old and new block during the growth
}

TEST(FileArena, SmallBlocksAndCopiesGoToTheHeapMovesKeepTheArena) {
  const std::string dir = testing::MakeTempDir();
  auto arena = std::make_shared<FileArena>(dir, std::size_t{1} << 20);
  RecVector small{FileArenaAllocator<Rec>(arena)};
  small.resize(1000);  // 16 kB < 1 MiB
  EXPECT_EQ(arena->bytes_in_use(), 0u);
  EXPECT_THAT(MappingPermissions(small.data()), ::testing::Not(HasSubstr("s")));

  RecVector big{FileArenaAllocator<Rec>(arena)};
  big.assign(100000, Rec{1, 2});
  const std::uint64_t in_use = arena->bytes_in_use();
  EXPECT_GT(in_use, 0u);
  const RecVector copy = big;  // a working copy: the heap
  EXPECT_EQ(copy.get_allocator().arena(), nullptr);
  EXPECT_EQ(arena->bytes_in_use(), in_use);
  EXPECT_EQ(copy[99999].b, 2u);
  const Rec* data = big.data();
  RecVector moved = std::move(big);  // the same block, the same arena
  EXPECT_EQ(moved.data(), data);
  EXPECT_EQ(moved.get_allocator().arena(), arena);
  RecVector assigned;
  assigned = std::move(moved);  // move assignment propagates the allocator
  EXPECT_EQ(assigned.data(), data);
  EXPECT_EQ(assigned.get_allocator().arena(), arena);
  assigned.clear();
  assigned.shrink_to_fit();
  EXPECT_EQ(arena->bytes_in_use(), 0u);

  // Without an arena the allocator is the heap.
  RecVector heap;
  heap.resize(200000);
  EXPECT_EQ(heap.get_allocator().arena(), nullptr);
  EXPECT_THAT(MappingPermissions(heap.data()), ::testing::Not(HasSubstr("s")));
}

TEST(FileArena, AMissingDirectoryIsAnInputErrorNamingIt) {
  const std::string missing = testing::MakeTempDir() + "/no/such/dir";
  FileArena arena(missing, 1);
  std::string why;
  EXPECT_FALSE(arena.Usable(&why));
  EXPECT_THAT(why, HasSubstr(missing));
  try {
    arena.Allocate(std::size_t{3} << 20);
    FAIL() << "expected an InputError";
  } catch (const InputError& e) {
    EXPECT_EQ(e.where(), missing);
    EXPECT_THAT(e.message(), HasSubstr("cannot create a temporary file for 3 MiB of points"));
  }
  // A regular file where the directory should be.
  const std::string file = testing::WriteTempFile("not_a_dir", "x");
  EXPECT_THROW(FileArena(file, 1).Allocate(4096), InputError);
  const std::string dir = testing::MakeTempDir();
  EXPECT_TRUE(FileArena(dir).Usable(&why));
  EXPECT_GT(FileArena(dir).FreeBytes(), 0u);
}

// posix_fallocate refused: the file-size limit (ulimit -f) stands in for a full disk, which a test
// cannot make. The block is refused before it is mapped (never a SIGBUS when its pages are
// touched).
TEST(FileArena, SpaceThatCannotBeReservedIsAnInputError) {
  const std::string dir = testing::MakeTempDir();
  FileArena arena(dir, 1);
  rlimit old{};
  ASSERT_EQ(::getrlimit(RLIMIT_FSIZE, &old), 0);
  rlimit small = old;
  small.rlim_cur = std::size_t{1} << 20;
  void (*old_handler)(int) = std::signal(SIGXFSZ, SIG_IGN);  // else the signal ends the process
  ASSERT_EQ(::setrlimit(RLIMIT_FSIZE, &small), 0);
  std::string message, where;
  try {
    arena.Allocate(std::size_t{8} << 20);
  } catch (const InputError& e) {
    message = e.message();
    where = e.where();
  }
  void* ok = nullptr;
  try {
    ok = arena.Allocate(std::size_t{512} << 10);  // under the limit
  } catch (const InputError&) {
  }
  ::setrlimit(RLIMIT_FSIZE, &old);
  std::signal(SIGXFSZ, old_handler);
  EXPECT_THAT(message, HasSubstr("cannot reserve 8 MiB of disk space for the points"));
  EXPECT_EQ(where, dir);
  ASSERT_NE(ok, nullptr);
  static_cast<char*>(ok)[(std::size_t{512} << 10) - 1] = 1;
  arena.Deallocate(ok, std::size_t{512} << 10);
  EXPECT_EQ(arena.bytes_in_use(), 0u);
}

}  // namespace
}  // namespace autotour
