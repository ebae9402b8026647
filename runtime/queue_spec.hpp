// What bounds a queue: an edge's, a tap's, a source.push inbox's.
#pragma once

#include <optional>
#include <string_view>

namespace mxr {

enum class QueuePolicy {
  Block,       // lossless: a full queue holds back whoever fills it
  DropOldest,  // a full queue drops its oldest packet (counted) to take the new one
  Latest,      // a mailbox of capacity 1: the new packet replaces the old (counted)
};
const char* to_string(QueuePolicy policy);
// "block", "drop_oldest", "latest"; nullopt for anything else.
inline std::optional<QueuePolicy> queue_policy(std::string_view name) {
  if (name == "block") return QueuePolicy::Block;
  if (name == "drop_oldest") return QueuePolicy::DropOldest;
  if (name == "latest") return QueuePolicy::Latest;
  return std::nullopt;
}

inline constexpr int kDefaultQueueCapacity = 4;

struct QueueSpec {
  int capacity = kDefaultQueueCapacity;
  QueuePolicy policy = QueuePolicy::Block;
};

}  // namespace mxr
