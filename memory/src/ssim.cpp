#include "vemx/memory/ssim.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

#include "vemx/common/errors.hpp"

namespace vemx::memory {

namespace {

/// A centred, normalised 1D kernel: scipy's uniform_filter(size) or gaussian_filter(sigma, truncate=3.5)
/// as scikit-image calls them (radius int(3.5 * sigma + 0.5): 5 for sigma 1.5, an 11x11 window).
std::vector<double> kernel(const SsimConfig& c) {
  std::vector<double> k;
  if (c.mode == SsimMode::skimage) {
    k.assign(std::size_t(c.uniform_window), 1.0 / c.uniform_window);
    return k;
  }
  const int radius = int(3.5 * c.gaussian_sigma + 0.5);
  double sum = 0.0;
  for (int x = -radius; x <= radius; ++x) {
    k.push_back(std::exp(-0.5 * x * x / (c.gaussian_sigma * c.gaussian_sigma)));
    sum += k.back();
  }
  for (double& v : k) v /= sum;
  return k;
}

/// Separable filtering, evaluated only where the whole window lies inside the image (the cropped region),
/// so the border mode never matters.
std::vector<double> filter_valid(const std::vector<double>& image, int w, int h, const std::vector<double>& k) {
  const int r = int(k.size() / 2);
  const int vw = w - 2 * r, vh = h - 2 * r;
  std::vector<double> rows(std::size_t(vw) * std::size_t(h)), out(std::size_t(vw) * std::size_t(vh));
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < vw; ++x) {
      double s = 0.0;
      for (std::size_t j = 0; j < k.size(); ++j) s += k[j] * image[std::size_t(y) * std::size_t(w) + std::size_t(x) + j];
      rows[std::size_t(y) * std::size_t(vw) + std::size_t(x)] = s;
    }
  for (int y = 0; y < vh; ++y)
    for (int x = 0; x < vw; ++x) {
      double s = 0.0;
      for (std::size_t j = 0; j < k.size(); ++j) s += k[j] * rows[(std::size_t(y) + j) * std::size_t(vw) + std::size_t(x)];
      out[std::size_t(y) * std::size_t(vw) + std::size_t(x)] = s;
    }
  return out;
}

}  // namespace

std::string_view to_string(SsimMode mode) { return fields::name_of(kSsimModes, mode); }

SsimMode ssim_mode_from_string(std::string_view name) {
  if (const auto mode = fields::value_of(kSsimModes, name)) return *mode;
  throw InvalidArgument("ssim mode", "'" + std::string(name) + "' is neither 'gaussian' nor 'skimage'");
}

GreyImage to_grey(const robot::Image& image) {
  if (image.channels != 1) throw InvalidArgument("image", "SSIM takes grey images, got " + std::to_string(image.channels) + " channels");
  GreyImage grey{image.width, image.height, std::vector<float>(image.pixels.size())};
  for (std::size_t i = 0; i < image.pixels.size(); ++i) grey.pixels[i] = float(image.pixels[i]) / 255.0f;
  return grey;
}

std::vector<GreyImage> to_grey(const std::vector<robot::Image>& frames) {
  std::vector<GreyImage> grey;
  grey.reserve(frames.size());
  for (const robot::Image& frame : frames) grey.push_back(to_grey(frame));
  return grey;
}

double ssim(const GreyImage& a, const GreyImage& b, const SsimConfig& c) {
  if (a.width != b.width || a.height != b.height)
    throw InvalidArgument("ssim", "image sizes differ (" + std::to_string(a.width) + "x" + std::to_string(a.height) + " and " +
                                      std::to_string(b.width) + "x" + std::to_string(b.height) + ")");
  const std::vector<double> k = kernel(c);
  const int window = int(k.size());
  if (a.width < window || a.height < window)
    throw InvalidArgument("ssim", "images of " + std::to_string(a.width) + "x" + std::to_string(a.height) + " are smaller than the " +
                                      std::to_string(window) + "x" + std::to_string(window) + " window");
  const int w = a.width, h = a.height;
  const std::size_t n = std::size_t(w) * std::size_t(h);
  std::vector<double> x(n), y(n), xx(n), yy(n), xy(n);
  for (std::size_t i = 0; i < n; ++i) {
    x[i] = a.pixels[i];
    y[i] = b.pixels[i];
    xx[i] = x[i] * x[i];
    yy[i] = y[i] * y[i];
    xy[i] = x[i] * y[i];
  }
  const auto ux = filter_valid(x, w, h, k), uy = filter_valid(y, w, h, k);
  const auto uxx = filter_valid(xx, w, h, k), uyy = filter_valid(yy, w, h, k), uxy = filter_valid(xy, w, h, k);
  // scikit-image: sample covariance (NP / (NP - 1)) in its default mode, population covariance with Gaussian weights.
  const double np = double(window) * double(window);
  const double cov_norm = c.mode == SsimMode::skimage ? np / (np - 1.0) : 1.0;
  const double c1 = c.k1 * c.k1, c2 = c.k2 * c.k2;  // data_range 1
  double sum = 0.0;
  for (std::size_t i = 0; i < ux.size(); ++i) {
    const double vx = cov_norm * (uxx[i] - ux[i] * ux[i]), vy = cov_norm * (uyy[i] - uy[i] * uy[i]);
    const double vxy = cov_norm * (uxy[i] - ux[i] * uy[i]);
    sum += ((2 * ux[i] * uy[i] + c1) * (2 * vxy + c2)) / ((ux[i] * ux[i] + uy[i] * uy[i] + c1) * (vx + vy + c2));
  }
  return sum / double(ux.size());
}

}  // namespace vemx::memory
