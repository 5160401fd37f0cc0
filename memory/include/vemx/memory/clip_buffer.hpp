#pragma once
// The last T camera frames, oldest first: the clip the episodic memory scores. (The paper's code fed
// them newest first by mistake.) With a stride s only every s-th pushed frame is kept.

#include <cstddef>
#include <deque>
#include <stdexcept>
#include <vector>

#include "vemx/memory/ssim.hpp"

namespace vemx::memory {

class ClipBuffer {
 public:
  explicit ClipBuffer(std::size_t length = 10, std::size_t stride = 1);

  /// Offers a frame; kept if it falls on the stride. Frames must all have the first frame's size.
  void push(GreyImage frame);
  bool full() const { return frames_.size() == length_; }
  std::size_t size() const { return frames_.size(); }
  std::size_t length() const { return length_; }
  /// The clip, oldest frame first. Throws std::logic_error before the buffer is full.
  std::vector<GreyImage> clip() const;
  void clear();

 private:
  std::size_t length_, stride_;
  std::size_t offered_ = 0;
  std::deque<GreyImage> frames_;
};

}  // namespace vemx::memory
