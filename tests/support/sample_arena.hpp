#pragma once
// Storage for what an idlc-generated sample points to (its char* strings and raw sequence buffers), for
// tests that build ROS 2 messages by hand: the sample must not outlive the arena.

#include <deque>
#include <memory>
#include <string>
#include <vector>

#include "dds.hpp"

namespace vemx::test {

class SampleArena {
 public:
  char* str(std::string s) {
    strings_.push_back(std::move(s));
    return strings_.back().data();
  }
  template <typename Seq, typename V>
  Seq seq(std::vector<V> v) {
    auto kept = std::make_shared<std::vector<V>>(std::move(v));
    keep_.push_back(kept);
    return ros2::dds::sequence_of<Seq>(*kept);
  }

 private:
  std::deque<std::string> strings_;
  std::vector<std::shared_ptr<void>> keep_;
};

}  // namespace vemx::test
