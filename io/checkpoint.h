#pragma once
// The checkpoint archive: a fixed header (magic, format version, a hash of the run's
// parameters, the particle count, the payload size), the payload (the engine's and the
// apparatus' state, serialised by them) and a CRC-32 over header and payload. Written
// atomically: a temporary file in the same folder, fsync, rename, fsync of the folder, so
// that a run killed at any moment leaves either the previous archive or the new one.
#include <cstddef>
#include <cstdint>
#include <string>

namespace dem {

// Version of the archive layout and of the payload it carries; a file of another version
// is refused (its payload would be read with the wrong layout).
constexpr std::uint32_t kCheckpointFormat = 3;

// What identifies the run an archive belongs to.
struct CheckpointIdentity {
  std::uint64_t parameter_hash = 0;  // hash of the parameters that shape the trajectory
  std::uint64_t n_particles = 0;     // particles of the set-up (mobile and fixed)
};

// CRC-32 (IEEE 802.3, reflected polynomial 0xEDB88320) of n bytes, continuing from crc
// (0 to start): crc32("123456789") = 0xCBF43926.
std::uint32_t crc32(const void* data, std::size_t n, std::uint32_t crc = 0);

// 64-bit FNV-1a hash of a byte string (for parameter hashes).
std::uint64_t fnv1a64(const std::string& bytes, std::uint64_t h = 0xcbf29ce484222325ull);

// Writes data to path atomically (temporary file path + ".tmp", fsync, rename, fsync of the
// folder). Throws InputError naming the path and the step that failed (disk full, ...).
void write_file_atomically(const std::string& path, const std::string& data);

// Writes an archive around payload (atomically).
void write_checkpoint(const std::string& path, const CheckpointIdentity& id, const std::string& payload);

// Reads an archive and returns its payload. Throws InputError with a one-line message
// naming the file and what differs: missing file, not an archive, another format version,
// truncated, checksum mismatch (corrupt), another particle count or (when
// check_parameters) another parameter hash than `expected`.
std::string read_checkpoint(const std::string& path, const CheckpointIdentity& expected,
                            bool check_parameters = true);

}  // namespace dem
