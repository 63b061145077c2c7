// A mutation loop standing in for libFuzzer where clang is not installed: built with GCC and
// AddressSanitizer + UndefinedBehaviorSanitizer, it feeds LLVMFuzzerTestOneInput with random
// mutations (bit flips, byte changes, insertions, deletions, copies and splices) of the seed
// inputs. No coverage guidance, so it finds less than libFuzzer per execution; the options
// are libFuzzer's, so that scripts call both alike:
//   fuzz_x [-runs=N] [-max_total_time=S] [-seed=N] [-max_len=N] CORPUS_DIR_OR_FILE...
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <random>
#include <string>
#include <vector>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size);
extern "C" int LLVMFuzzerInitialize(int* argc, char*** argv) __attribute__((weak));

namespace {

using Bytes = std::vector<std::uint8_t>;

Bytes read_file(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  return Bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

void mutate(Bytes& b, const std::vector<Bytes>& pool, std::mt19937_64& rng, std::size_t max_len) {
  auto pick = [&](std::size_t n) { return n == 0 ? 0 : static_cast<std::size_t>(rng() % n); };
  const int n_ops = 1 + static_cast<int>(rng() % 8);
  for (int op = 0; op < n_ops; ++op) {
    switch (rng() % 8) {
      case 0:  // flip a bit
        if (!b.empty()) b[pick(b.size())] ^= static_cast<std::uint8_t>(1u << (rng() % 8));
        break;
      case 1:  // random byte
        if (!b.empty()) b[pick(b.size())] = static_cast<std::uint8_t>(rng());
        break;
      case 2: {  // interesting byte: digits, separators, signs, line ends
        static const char kChars[] = "0123456789.,-+eE \n\t#;/\\:";
        if (!b.empty()) b[pick(b.size())] = static_cast<std::uint8_t>(kChars[rng() % (sizeof kChars - 1)]);
        break;
      }
      case 3: {  // insert bytes
        const std::size_t at = pick(b.size() + 1), n = 1 + rng() % 8;
        for (std::size_t k = 0; k < n; ++k) b.insert(b.begin() + at, static_cast<std::uint8_t>(rng()));
        break;
      }
      case 4: {  // erase a range
        if (b.empty()) break;
        const std::size_t at = pick(b.size()), n = 1 + pick(std::min<std::size_t>(b.size() - at, 16));
        b.erase(b.begin() + at, b.begin() + at + n);
        break;
      }
      case 5: {  // duplicate a range
        if (b.empty()) break;
        const std::size_t at = pick(b.size()), n = 1 + pick(std::min<std::size_t>(b.size() - at, 64));
        const Bytes chunk(b.begin() + at, b.begin() + at + n);
        b.insert(b.begin() + pick(b.size() + 1), chunk.begin(), chunk.end());
        break;
      }
      case 6: {  // splice with another input
        const Bytes& o = pool[pick(pool.size())];
        if (o.empty()) break;
        const std::size_t from = pick(o.size()), n = 1 + pick(std::min<std::size_t>(o.size() - from, 128));
        const std::size_t at = pick(b.size() + 1);
        b.insert(b.begin() + at, o.begin() + from, o.begin() + from + n);
        break;
      }
      case 7:  // truncate
        if (!b.empty()) b.resize(pick(b.size()));
        break;
    }
  }
  if (b.size() > max_len) b.resize(max_len);
}

}  // namespace

int main(int argc, char** argv) {
  if (LLVMFuzzerInitialize) LLVMFuzzerInitialize(&argc, &argv);
  long long runs = -1;
  double max_time = 0.0;
  std::uint64_t seed = 1;
  std::size_t max_len = 4096;
  std::vector<Bytes> pool;
  for (int a = 1; a < argc; ++a) {
    const std::string arg = argv[a];
    if (arg.rfind("-runs=", 0) == 0) runs = std::atoll(arg.c_str() + 6);
    else if (arg.rfind("-max_total_time=", 0) == 0) max_time = std::atof(arg.c_str() + 16);
    else if (arg.rfind("-seed=", 0) == 0) seed = std::strtoull(arg.c_str() + 6, nullptr, 10);
    else if (arg.rfind("-max_len=", 0) == 0) max_len = std::strtoull(arg.c_str() + 9, nullptr, 10);
    else if (!arg.empty() && arg[0] == '-') continue;  // other libFuzzer options: ignored
    else if (std::filesystem::is_directory(arg)) {
      for (const auto& e : std::filesystem::directory_iterator(arg))
        if (e.is_regular_file()) pool.push_back(read_file(e.path()));
    } else {
      pool.push_back(read_file(arg));
    }
  }
  if (pool.empty()) pool.emplace_back();
  for (const Bytes& b : pool) LLVMFuzzerTestOneInput(b.data(), b.size());  // the seeds as they are
  if (runs < 0 && max_time <= 0.0) runs = 100000;
  std::mt19937_64 rng(seed);
  const auto t0 = std::chrono::steady_clock::now();
  long long n = 0;
  Bytes b;
  for (; runs < 0 || n < runs; ++n) {
    if ((n & 255) == 0 && max_time > 0.0 &&
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() > max_time)
      break;
    b = pool[rng() % pool.size()];
    mutate(b, pool, rng, max_len);
    LLVMFuzzerTestOneInput(b.data(), b.size());
    if (rng() % 64 == 0 && pool.size() < 4096) pool.push_back(b);  // keep some mutants
  }
  std::printf("Done %lld runs in %.0f second(s) (mutation loop, seed %llu)\n", n,
              std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(),
              static_cast<unsigned long long>(seed));
  return 0;
}
