// Sources fed from outside the graph (source.push): what a runner that can feed them
// (the scheduler, so mxr::Pipeline) offers such a node beside its OpenContext and Context.
// A node reaches it by dynamic_cast; a runner without it (NodeRunner) cannot feed a source.
#pragma once

#include <functional>
#include <string>

#include "runtime/graph.hpp"
#include "runtime/node.hpp"

namespace mxr {

class FeedOpenContext {
 public:
  // Packets pushed by the application (Pipeline::push) wait in an inbox bounded by
  // `inbox`, and each firing takes one (FeedContext::pushed). `check` runs in the pushing
  // thread and returns what is wrong with a packet, "" when it is fine.
  virtual void set_inbox(QueueSpec inbox, std::function<std::string(const Packet&)> check) = 0;

 protected:
  ~FeedOpenContext() = default;
};

class FeedContext {
 public:
  // The packet pushed for this firing, stamped with its seq and capture time.
  virtual const Packet* pushed() const = 0;

 protected:
  ~FeedContext() = default;
};

}  // namespace mxr
