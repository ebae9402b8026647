// A packet: an immutable, shared value with the frame index (seq) a source gave it and
// the time it was captured. Fan-out copies the handle, never the value.
#pragma once

#include <cstdint>
#include <memory>
#include <typeindex>
#include <typeinfo>

#include "runtime/error.hpp"

namespace mxr {

using Nanos = std::int64_t;  // steady-clock nanoseconds

class Packet {
 public:
  Packet() = default;

  template <class T>
  static Packet make(T value, std::int64_t seq, Nanos capture) {
    Packet p;
    p.value_ = std::make_shared<const T>(std::move(value));
    p.type_ = &typeid(T);
    p.seq_ = seq;
    p.capture_ = capture;
    return p;
  }

  // The same value under another seq / capture time (util.delay, sources that re-stamp).
  Packet restamped(std::int64_t seq, Nanos capture) const {
    Packet p = *this;
    p.seq_ = seq;
    p.capture_ = capture;
    return p;
  }

  bool empty() const { return value_ == nullptr; }
  std::int64_t seq() const { return seq_; }
  Nanos capture() const { return capture_; }
  const std::type_info& type() const { return *type_; }
  const void* raw() const { return value_.get(); }

  template <class T>
  bool holds() const {
    return type_ != nullptr && *type_ == typeid(T);
  }

  template <class T>
  const T& get() const {
    if (!holds<T>())
      throw Error(std::string("packet holds ") + (type_ ? type_->name() : "nothing") +
                  ", not " + typeid(T).name());
    return *static_cast<const T*>(value_.get());
  }

 private:
  std::shared_ptr<const void> value_;
  const std::type_info* type_ = nullptr;
  std::int64_t seq_ = 0;
  Nanos capture_ = 0;
};

}  // namespace mxr
