#pragma once
// A fixed-capacity double-ended queue over storage allocated once: push_back, pop_front,
// insert in the middle and truncation, none of which allocate. The navigator's history
// (navigator_impl.hpp) keeps its IMU samples, snapshots and events in these, so feed_imu() never
// touches the heap.
#include <cassert>
#include <cstddef>
#include <utility>
#include <vector>

namespace prenav::nav::detail {

template <typename T>
class BoundedDeque {
 public:
  explicit BoundedDeque(std::size_t capacity = 0) : slots_(capacity) {}

  std::size_t size() const { return size_; }
  std::size_t capacity() const { return slots_.size(); }
  bool empty() const { return size_ == 0; }
  bool full() const { return size_ == slots_.size(); }

  T& operator[](std::size_t i) { return slots_[(head_ + i) % slots_.size()]; }
  const T& operator[](std::size_t i) const { return slots_[(head_ + i) % slots_.size()]; }
  T& front() { return (*this)[0]; }
  T& back() { return (*this)[size_ - 1]; }
  const T& front() const { return (*this)[0]; }
  const T& back() const { return (*this)[size_ - 1]; }

  /// The slot at the back, grown by one (assigned by the caller). Precondition: !full().
  T& emplace_back() {
    assert(!full());
    ++size_;
    return back();
  }
  void push_back(const T& v) { emplace_back() = v; }
  void pop_front() {
    assert(!empty());
    head_ = (head_ + 1) % slots_.size();
    --size_;
  }
  /// Keep the first n elements.
  void truncate(std::size_t n) {
    if (n < size_) size_ = n;
  }
  /// Insert at position i (0 <= i <= size()), shifting the later elements back; returns the
  /// new element's slot. Precondition: !full().
  T& insert(std::size_t i) {
    assert(!full() && i <= size_);
    ++size_;
    for (std::size_t k = size_ - 1; k > i; --k) std::swap((*this)[k], (*this)[k - 1]);
    return (*this)[i];
  }
  void clear() { head_ = size_ = 0; }

 private:
  std::vector<T> slots_;
  std::size_t head_ = 0;
  std::size_t size_ = 0;
};

}  // namespace prenav::nav::detail
