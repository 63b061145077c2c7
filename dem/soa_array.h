#pragma once
// Growable array of a trivially copyable type for structure-of-arrays storage. Each array
// starts at a different offset within a 4 KiB page (its "slot"): arrays of equal length
// allocated separately would otherwise all start at the same page offset, so that the
// i-th elements of twenty arrays map to the same L1 cache set and loads alias stores
// (measured: a 6x slower integration loop on 29,298 particles).
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <iterator>
#include <cstring>
#include <new>
#include <type_traits>

namespace dem {

template <typename T>
class SoaArray {
  static_assert(std::is_trivially_copyable_v<T>, "SoaArray holds trivially copyable types");

 public:
  using value_type = T;
  using iterator = T*;
  using const_iterator = const T*;

  explicit SoaArray(unsigned slot = 0) : slot_(slot) {}
  SoaArray(const SoaArray& o) : slot_(o.slot_) { assign(o.begin(), o.end()); }
  SoaArray(SoaArray&& o) noexcept
      : slot_(o.slot_), raw_(o.raw_), data_(o.data_), size_(o.size_), cap_(o.cap_) {
    o.raw_ = nullptr; o.data_ = nullptr; o.size_ = o.cap_ = 0;
  }
  SoaArray& operator=(const SoaArray& o) {
    if (this != &o) assign(o.begin(), o.end());
    return *this;
  }
  SoaArray& operator=(SoaArray&& o) noexcept {
    if (this != &o) {
      std::free(raw_);
      raw_ = o.raw_; data_ = o.data_; size_ = o.size_; cap_ = o.cap_;
      o.raw_ = nullptr; o.data_ = nullptr; o.size_ = o.cap_ = 0;
    }
    return *this;
  }
  ~SoaArray() { std::free(raw_); }

  std::size_t size() const { return size_; }
  bool empty() const { return size_ == 0; }
  std::size_t capacity() const { return cap_; }
  T* data() { return data_; }
  const T* data() const { return data_; }
  T& operator[](std::size_t i) { return data_[i]; }
  const T& operator[](std::size_t i) const { return data_[i]; }
  T* begin() { return data_; }
  T* end() { return data_ + size_; }
  const T* begin() const { return data_; }
  const T* end() const { return data_ + size_; }
  T& back() { return data_[size_ - 1]; }

  void reserve(std::size_t n) {
    if (n <= cap_) return;
    constexpr std::size_t kPage = 4096, kLine = 64;
    const std::size_t offset = (static_cast<std::size_t>(slot_) * 5 * kLine) % kPage;
    void* raw = std::malloc(n * sizeof(T) + kPage + offset);
    if (!raw) throw std::bad_alloc();
    const auto base = (reinterpret_cast<std::uintptr_t>(raw) + kPage - 1) & ~(kPage - 1);
    T* data = reinterpret_cast<T*>(base + offset);
    if (size_) std::memcpy(data, data_, size_ * sizeof(T));
    std::free(raw_);
    raw_ = raw;
    data_ = data;
    cap_ = n;
  }
  // Lowers the capacity to max(n, size()) (a new allocation in the same slot).
  void shrink_capacity(std::size_t n) {
    n = std::max(n, size_);
    if (n >= cap_) return;
    SoaArray b(slot_);
    b.reserve(n);
    if (size_) std::memcpy(b.data_, data_, size_ * sizeof(T));
    b.size_ = size_;
    *this = std::move(b);
  }
  void push_back(const T& v) {
    if (size_ == cap_) reserve(std::max<std::size_t>(16, 2 * cap_));
    data_[size_++] = v;
  }
  void resize(std::size_t n, const T& v = T{}) {
    reserve(n);
    for (std::size_t i = size_; i < n; ++i) data_[i] = v;
    size_ = n;
  }
  void assign(std::size_t n, const T& v) {
    size_ = 0;
    resize(n, v);
  }
  template <typename It>
  void assign(It first, It last) {
    const auto n = static_cast<std::size_t>(std::distance(first, last));
    if (n > cap_) {
      SoaArray tmp(slot_);
      tmp.reserve(n);
      std::copy(first, last, tmp.data_);
      tmp.size_ = n;
      *this = std::move(tmp);
      return;
    }
    std::copy(first, last, data_);
    size_ = n;
  }
  void clear() { size_ = 0; }

 private:
  unsigned slot_ = 0;
  void* raw_ = nullptr;
  T* data_ = nullptr;
  std::size_t size_ = 0, cap_ = 0;
};

}  // namespace dem
