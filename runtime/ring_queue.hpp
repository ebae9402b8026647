// A FIFO on a power-of-two ring that only grows: once a queue has reached its working
// size, pushing and popping never allocate.
#pragma once

#include <cstddef>
#include <utility>
#include <vector>

namespace mxr {

template <class T>
class RingQueue {
 public:
  explicit RingQueue(std::size_t capacity = 4) {
    std::size_t n = 1;
    while (n < capacity) n <<= 1;
    items_.resize(n);
  }

  bool empty() const { return size_ == 0; }
  std::size_t size() const { return size_; }
  T& front() { return items_[head_]; }
  const T& front() const { return items_[head_]; }
  T& back() { return items_[(head_ + size_ - 1) & (items_.size() - 1)]; }

  void push(T value) {
    if (size_ == items_.size()) grow();
    items_[(head_ + size_) & (items_.size() - 1)] = std::move(value);
    ++size_;
  }
  T pop() {
    T value = std::move(items_[head_]);
    items_[head_] = T();
    head_ = (head_ + 1) & (items_.size() - 1);
    --size_;
    return value;
  }
  void clear() {
    while (!empty()) pop();
  }

 private:
  void grow() {
    std::vector<T> bigger(items_.size() * 2);
    for (std::size_t i = 0; i < size_; ++i) bigger[i] = std::move(items_[(head_ + i) & (items_.size() - 1)]);
    items_ = std::move(bigger);
    head_ = 0;
  }
  std::vector<T> items_;
  std::size_t head_ = 0, size_ = 0;
};

}  // namespace mxr
