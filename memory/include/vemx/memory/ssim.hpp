#pragma once
// Structural similarity (Wang et al. 2004), the episodic memory's novelty signal, in the two modes of
// DESIGN.md. Each is defined as a scikit-image 0.19.3 call, so each has a peer to be checked against:
//   skimage:  structural_similarity(a, b, data_range=1)  (what the paper's code ran: 7x7 uniform window,
//             sample covariance, borders cropped)
//   gaussian: structural_similarity(a, b, data_range=1, gaussian_weights=True, sigma=1.5,
//             use_sample_covariance=False)  (11x11 Gaussian window, borders cropped)

#include <string_view>
#include <tuple>
#include <vector>

#include "vemx/fields/fields.hpp"
#include "vemx/robot/types.hpp"

namespace vemx::memory {

enum class SsimMode { gaussian, skimage };
inline constexpr fields::Choice<SsimMode> kSsimModes[] = {{SsimMode::gaussian, "gaussian"}, {SsimMode::skimage, "skimage"}};
std::string_view to_string(SsimMode mode);
/// Parses "gaussian" or "skimage"; throws vemx::InvalidArgument naming the value otherwise.
SsimMode ssim_mode_from_string(std::string_view name);

/// A grey image with pixels in [0, 1], row-major.
struct GreyImage {
  int width = 0;
  int height = 0;
  std::vector<float> pixels;
};

/// 8-bit grey pixels scaled to [0, 1]. Refuses images that are not single-channel.
GreyImage to_grey(const robot::Image& image);
/// Each frame of a clip to grey, in order.
std::vector<GreyImage> to_grey(const std::vector<robot::Image>& frames);

struct SsimConfig {
  SsimMode mode = SsimMode::gaussian;
  double k1 = 0.01;
  double k2 = 0.03;
  double gaussian_sigma = 1.5;
  int uniform_window = 7;

  /// The settable fields (DESIGN.md §5): the mode only; k1, k2, gaussian_sigma and uniform_window are what
  /// the two modes are (each tested against scikit-image), not tunables.
  static constexpr auto fields() {
    using namespace vemx::fields;
    return std::tuple{choice("mode", &SsimConfig::mode, kSsimModes, "gaussian: 11x11 Gaussian window; skimage: 7x7 uniform, the paper's code")};
  }
};

/// Mean SSIM over the image, borders cropped by the window's radius. Throws vemx::InvalidArgument when the
/// sizes differ or the images are smaller than the window.
double ssim(const GreyImage& a, const GreyImage& b, const SsimConfig& config = {});

/// ssim() and the SSIM map's mean down each column of the cropped region, left to right: how well the
/// images match by direction. The columns are the window centres `radius` to `width - 1 - radius`, and
/// their mean is `ssim`.
struct SsimProfile {
  double ssim = 0.0;
  std::vector<double> columns;
};
SsimProfile ssim_profile(const GreyImage& a, const GreyImage& b, const SsimConfig& config = {});

}  // namespace vemx::memory
