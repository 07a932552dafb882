// LAZ decoding benchmark (issue 16): LAZ read vs reading its uncompressed LAS twin, side by side
// in one run, both from memory (the bytes are loaded once, so the page cache and the disk are
// out of the measurement), both through ReadScanFromBytes (2 threads, as ReadScan).
//
// Inputs, from ../shared/data/peer_pdal/laz/ (read in place, never copied):
//  * autzen_trim.laz / .las (110,000 points, PDRF 3, 3 chunks): small, so every figure is the
//    median over --reps rounds;
//  * a "big autzen": autotour cannot write LAZ, so the benchmark splices one in memory: autzen's
//    two full 50,000-point chunks repeated --copies times (a valid LAZ file: its chunk table is
//    re-encoded with the test encoder, laz/test_arithmetic_encoder.h), and its twin made of the
//    same records. Enough chunks to keep both threads busy, like a real 10^7-point file;
//  * lone-star.laz (518,862 points, PDRF 1, no twin): LAZ alone.
// Prints points per second and the ratio LAZ time / LAS time.
//
// Usage: laz_bench [--reps R] [--copies C] [--data DIR]

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "autotour/io/laz/laszip_vlr.h"
#include "autotour/io/laz/test_arithmetic_encoder.h"
#include "autotour/io/read_scan.h"
#include "autotour/io/readers.h"

namespace {

using Bytes = std::vector<std::uint8_t>;

double Seconds(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// CPU seconds of the whole process (all threads): on a shared machine the wall time depends on
// the other jobs, the CPU time much less.
double CpuSeconds() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

Bytes Load(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) {
    std::fprintf(stderr, "laz_bench: cannot read %s\n", path.c_str());
    std::exit(2);
  }
  return {std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>()};
}

template <typename T>
T Get(const Bytes& b, std::size_t at) {
  T v;
  std::memcpy(&v, b.data() + at, sizeof(T));
  return v;
}
template <typename T>
void Put(Bytes* b, std::size_t at, T v) {
  std::memcpy(b->data() + at, &v, sizeof(T));
}

struct Timing {
  double wall = 0;  // median wall seconds of one read
  double cpu = 0;   // median CPU seconds (all threads) of one read
};

// Medians of ReadScanFromBytes(bytes) over `reps` rounds (after one warm-up round).
Timing TimeRead(const Bytes& bytes, const std::string& name, std::size_t points, int reps) {
  std::vector<double> t, c;
  for (int r = 0; r <= reps; ++r) {
    const auto t0 = std::chrono::steady_clock::now();
    const double c0 = CpuSeconds();
    const autotour::io::Scan scan = autotour::io::ReadScanFromBytes(bytes, name);
    const double s = Seconds(t0);
    const double cpu = CpuSeconds() - c0;
    if (scan.cloud.size() != points) {
      std::fprintf(stderr, "laz_bench: %s gave %zu points, %zu expected\n", name.c_str(),
                   scan.cloud.size(), points);
      std::exit(1);
    }
    if (r > 0) {
      t.push_back(s);
      c.push_back(cpu);
    }
  }
  return {Median(t), Median(c)};
}

// A LAZ of autzen_trim's chunks 0 and 1 repeated `copies` times, and its LAS twin.
void SpliceBigAutzen(const Bytes& laz, const Bytes& las, int copies, Bytes* big_laz,
                     Bytes* big_las) {
  namespace laz_ns = autotour::io::laz;
  const std::size_t points_at = Get<std::uint32_t>(laz, 96);
  laz_ns::LaszipInfo info;
  info.compressor = laz_ns::Compressor::kPointwiseChunked;
  info.chunk_size = 50000;
  info.items = {{laz_ns::ItemType::kPoint10, 20, 2},
                {laz_ns::ItemType::kGpsTime11, 8, 2},
                {laz_ns::ItemType::kRgb12, 6, 2}};
  const laz_ns::ChunkTable table =
      laz_ns::ReadChunkTable(info, laz, points_at, laz.size(), 110000, "autzen_trim.laz");
  const std::uint32_t n = 100000u * static_cast<std::uint32_t>(copies);

  *big_laz = Bytes(laz.begin(), laz.begin() + static_cast<std::ptrdiff_t>(points_at) + 8);
  std::vector<std::uint32_t> sizes;
  for (int c = 0; c < copies; ++c) {
    for (int k = 0; k < 2; ++k) {
      const laz_ns::Chunk& chunk = table.chunks[k];
      big_laz->insert(big_laz->end(), laz.begin() + static_cast<std::ptrdiff_t>(chunk.offset),
                      laz.begin() + static_cast<std::ptrdiff_t>(chunk.offset + chunk.bytes));
      sizes.push_back(static_cast<std::uint32_t>(chunk.bytes));
    }
  }
  const std::int64_t table_at = static_cast<std::int64_t>(big_laz->size());
  Put(big_laz, points_at, table_at);
  laz_ns::testing::ArithmeticEncoder enc;
  laz_ns::testing::IntegerCompressor ic(&enc, 32, 2);
  std::uint32_t last = 0;
  for (std::uint32_t s : sizes) {
    ic.Compress(static_cast<std::int32_t>(last), static_cast<std::int32_t>(s), 1);
    last = s;
  }
  const Bytes coded = enc.Done();
  const std::uint32_t head[2] = {0, static_cast<std::uint32_t>(sizes.size())};
  big_laz->insert(big_laz->end(), reinterpret_cast<const std::uint8_t*>(head),
                  reinterpret_cast<const std::uint8_t*>(head) + 8);
  big_laz->insert(big_laz->end(), coded.begin(), coded.end());
  Put(big_laz, 107, n);

  const std::size_t las_at = Get<std::uint32_t>(las, 96);
  const std::size_t length = Get<std::uint16_t>(las, 105);
  *big_las = Bytes(las.begin(), las.begin() + static_cast<std::ptrdiff_t>(las_at));
  for (int c = 0; c < copies; ++c) {
    big_las->insert(big_las->end(), las.begin() + static_cast<std::ptrdiff_t>(las_at),
                    las.begin() + static_cast<std::ptrdiff_t>(las_at + 100000 * length));
  }
  Put(big_las, 107, n);
}

// One table row: wall time and rate, CPU time and the rate per CPU-second (what one core
// decodes), for the LAZ and, when given, its twin; then the LAZ/LAS wall-time ratio.
void Row(const char* what, std::size_t points, Timing laz, Timing las) {
  const double p = static_cast<double>(points);
  std::printf("| %s | %zu | %.4f | %.2f | %.4f | %.2f |", what, points, laz.wall,
              p / laz.wall / 1e6, laz.cpu, p / laz.cpu / 1e6);
  if (las.wall > 0) {
    std::printf(" %.4f | %.1f | %.1f |\n", las.wall, p / las.wall / 1e6, laz.wall / las.wall);
  } else {
    std::printf(" - | - | - |\n");
  }
}

}  // namespace

int main(int argc, char** argv) {
  int reps = 11, copies = 50;
  std::string dir = "../shared/data/peer_pdal/laz";
  if (const char* env = std::getenv("AUTOTOUR_SHARED_DATA"))
    dir = std::string(env) + "/peer_pdal/laz";
  for (int i = 1; i + 1 < argc; i += 2) {
    if (!std::strcmp(argv[i], "--reps")) {
      reps = std::max(1, std::atoi(argv[i + 1]));
    } else if (!std::strcmp(argv[i], "--copies")) {
      copies = std::max(1, std::atoi(argv[i + 1]));
    } else if (!std::strcmp(argv[i], "--data")) {
      dir = argv[i + 1];
    }
  }
  const Bytes autzen_laz = Load(dir + "/autzen_trim.laz"),
              autzen_las = Load(dir + "/autzen_trim.las");
  const Bytes lone_star = Load(dir + "/lone-star.laz");
  Bytes big_laz, big_las;
  SpliceBigAutzen(autzen_laz, autzen_las, copies, &big_laz, &big_las);
  const std::size_t big_n = 100000u * static_cast<std::size_t>(copies);

  std::printf(
      "| input | points | LAZ wall s | LAZ M pts/s | LAZ CPU s | LAZ M pts/CPU-s | LAS wall s "
      "| LAS M pts/s | LAZ/LAS wall |\n|---|---|---|---|---|---|---|---|---|\n");
  Row("autzen_trim", 110000, TimeRead(autzen_laz, "autzen_trim.laz", 110000, reps),
      TimeRead(autzen_las, "autzen_trim.las", 110000, reps));
  const std::string big_name = "autzen x" + std::to_string(2 * copies) + " chunks";
  Row(big_name.c_str(), big_n, TimeRead(big_laz, "big.laz", big_n, std::max(3, reps / 3)),
      TimeRead(big_las, "big.las", big_n, std::max(3, reps / 3)));
  Row("lone-star", 518862, TimeRead(lone_star, "lone-star.laz", 518862, reps), Timing{});
  std::printf(
      "\nReadScanFromBytes from memory, 2 threads; LAZ %.1f MB vs LAS %.1f MB for the big "
      "file; median of %d rounds (%d for the big file)\n",
      big_laz.size() / 1e6, big_las.size() / 1e6, reps, std::max(3, reps / 3));
  return 0;
}
