#pragma once
// Shared helpers of the fuzz targets: the readers take file names, so each input is written
// to a per-process temporary file first.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <string>

namespace gb_fuzz {

// Writes the input to /dev/shm/gb_fuzz_<tag>_<pid><suffix> (memory, not disk; /tmp where
// /dev/shm is missing) and returns the path.
inline std::string write_input(const char* tag, const char* suffix, const std::uint8_t* data,
                               std::size_t size) {
  static const bool shm = access("/dev/shm", W_OK) == 0;
  const std::string path = std::string(shm ? "/dev/shm" : "/tmp") + "/gb_fuzz_" + std::string(tag) + "_" +
                           std::to_string(static_cast<long>(getpid())) + suffix;
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) return path;
  if (size > 0) std::fwrite(data, 1, size, f);
  std::fclose(f);
  return path;
}

// An error message must be one line: the readers promise it.
inline void check_one_line(const char* what) {
  for (const char* c = what; *c; ++c)
    if (*c == '\n') __builtin_trap();
}

}  // namespace gb_fuzz
