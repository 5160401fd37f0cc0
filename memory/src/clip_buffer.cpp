#include "vemx/memory/clip_buffer.hpp"

#include <string>

#include "vemx/common/errors.hpp"

namespace vemx::memory {

ClipBuffer::ClipBuffer(std::size_t length, std::size_t stride) : length_(length), stride_(stride) {
  require(length > 0, "clip length", "must be at least 1");
  require(stride > 0, "clip stride", "must be at least 1");
}

void ClipBuffer::push(GreyImage frame) {
  if (!frames_.empty() && (frame.width != frames_.front().width || frame.height != frames_.front().height))
    throw InvalidArgument("clip frame", std::to_string(frame.width) + "x" + std::to_string(frame.height) + " differs from the clip's " +
                                            std::to_string(frames_.front().width) + "x" + std::to_string(frames_.front().height));
  if (offered_++ % stride_ != 0) return;
  frames_.push_back(std::move(frame));
  if (frames_.size() > length_) frames_.pop_front();
}

std::vector<GreyImage> ClipBuffer::clip() const {
  if (!full()) throw std::logic_error("clip: " + std::to_string(frames_.size()) + " of " + std::to_string(length_) + " frames so far");
  return {frames_.begin(), frames_.end()};
}

void ClipBuffer::clear() {
  frames_.clear();
  offered_ = 0;
}

}  // namespace vemx::memory
