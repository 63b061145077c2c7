#pragma once
// Raw binary (de)serialisation of trivially copyable values and arrays, for checkpoints.
#include <algorithm>
#include <cstdint>
#include <istream>
#include <ostream>
#include <string>
#include <type_traits>
#include <vector>

#include "dem/errors.h"
#include "dem/soa_array.h"

namespace dem::bin {

template <typename T>
void put(std::ostream& o, const T& v) {
  static_assert(std::is_trivially_copyable_v<T>);
  o.write(reinterpret_cast<const char*>(&v), sizeof v);
}
template <typename T>
void get(std::istream& i, T& v) {
  static_assert(std::is_trivially_copyable_v<T>);
  i.read(reinterpret_cast<char*>(&v), sizeof v);
  if (!i) throw InputError("checkpoint is truncated");
}
template <typename Array>
void put_array(std::ostream& o, const Array& a) {
  const std::uint64_t n = a.size();
  put(o, n);
  if (n) o.write(reinterpret_cast<const char*>(a.data()), static_cast<std::streamsize>(n * sizeof(a[0])));
}
template <typename Array>
void get_array(std::istream& i, Array& a) {
  std::uint64_t n = 0;
  get(i, n);
  const std::uint64_t element = sizeof(a[0]);
  if (n > (std::uint64_t{1} << 40) / element) throw InputError("checkpoint is corrupt (array size)");
  // Read in chunks of about 1 MiB, growing the array as the data arrives: a corrupt count
  // then ends in "truncated" instead of an allocation of the size it claims.
  const std::uint64_t chunk = (std::uint64_t{1} << 20) / element + 1;
  a.resize(0);
  for (std::uint64_t done = 0; done < n;) {
    const std::uint64_t m = std::min(chunk, n - done);
    a.resize(static_cast<std::size_t>(done + m));
    i.read(reinterpret_cast<char*>(a.data()) + done * element, static_cast<std::streamsize>(m * element));
    if (!i) throw InputError("checkpoint is truncated");
    done += m;
  }
}
inline void put_string(std::ostream& o, const std::string& s) { put_array(o, s); }
inline void get_string(std::istream& i, std::string& s) { get_array(i, s); }

}  // namespace dem::bin
