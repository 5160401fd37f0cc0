#include "vemx/memory/ssim.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "kernels.hpp"  // VEMX_VECTOR_KERNEL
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
/// so the border mode never matters. Each pass runs its innermost loop along a row, over contiguous pixels,
/// so that it vectorises; each output still sums its taps in kernel order.
VEMX_VECTOR_KERNEL void filter_valid(const double* image, int w, int h, const std::vector<double>& k, double* rows, double* out) {
  const int taps = int(k.size()), r = taps / 2;
  const int vw = w - 2 * r, vh = h - 2 * r;
  for (int y = 0; y < h; ++y) {
    const double* in = image + std::ptrdiff_t(y) * w;
    double* row = rows + std::ptrdiff_t(y) * vw;
    for (int x = 0; x < vw; ++x) row[x] = 0.0;
    for (int j = 0; j < taps; ++j) {
      const double tap = k[std::size_t(j)];
      for (int x = 0; x < vw; ++x) row[x] += tap * in[x + j];
    }
  }
  for (int y = 0; y < vh; ++y) {
    double* o = out + std::ptrdiff_t(y) * vw;
    for (int x = 0; x < vw; ++x) o[x] = 0.0;
    for (int j = 0; j < taps; ++j) {
      const double tap = k[std::size_t(j)], *row = rows + std::ptrdiff_t(y + j) * vw;
      for (int x = 0; x < vw; ++x) o[x] += tap * row[x];
    }
  }
}

/// The mean of the SSIM map over the valid region of two w x h images: the five local moments by
/// filter_valid, then the SSIM formula per pixel (c1, c2 for data range 1). Where `columns` is given (one
/// per valid column), each gets its column's mean.
VEMX_VECTOR_KERNEL double mean_ssim(const float* a, const float* b, int w, int h, const std::vector<double>& k, double cov_norm, double c1, double c2,
                                    double* columns) {
  const int window = int(k.size());
  const std::size_t n = std::size_t(w) * std::size_t(h), valid = std::size_t(w - window + 1) * std::size_t(h - window + 1);
  // The five images to filter (x, y, xx, yy, xy), their five filtered ones, and one scratch for the row pass.
  std::vector<double> buffer(5 * n + 5 * valid + std::size_t(w - window + 1) * std::size_t(h));
  double *x = buffer.data(), *y = x + n, *xx = y + n, *yy = xx + n, *xy = yy + n;
  double *ux = xy + n, *uy = ux + valid, *uxx = uy + valid, *uyy = uxx + valid, *uxy = uyy + valid, *rows = uxy + valid;
  for (std::size_t i = 0; i < n; ++i) {
    x[i] = a[i];
    y[i] = b[i];
    xx[i] = x[i] * x[i];
    yy[i] = y[i] * y[i];
    xy[i] = x[i] * y[i];
  }
  filter_valid(x, w, h, k, rows, ux);
  filter_valid(y, w, h, k, rows, uy);
  filter_valid(xx, w, h, k, rows, uxx);
  filter_valid(yy, w, h, k, rows, uyy);
  filter_valid(xy, w, h, k, rows, uxy);
  const std::size_t valid_width = std::size_t(w - window + 1), valid_height = valid / valid_width;
  if (columns) std::fill(columns, columns + valid_width, 0.0);
  double sum = 0.0;
  for (std::size_t row = 0, i = 0; row < valid_height; ++row)
    for (std::size_t column = 0; column < valid_width; ++column, ++i) {
      const double vx = cov_norm * (uxx[i] - ux[i] * ux[i]), vy = cov_norm * (uyy[i] - uy[i] * uy[i]);
      const double vxy = cov_norm * (uxy[i] - ux[i] * uy[i]);
      const double value = ((2 * ux[i] * uy[i] + c1) * (2 * vxy + c2)) / ((ux[i] * ux[i] + uy[i] * uy[i] + c1) * (vx + vy + c2));
      sum += value;
      if (columns) columns[column] += value;
    }
  if (columns)
    for (std::size_t column = 0; column < valid_width; ++column) columns[column] /= double(valid_height);
  return sum / double(valid);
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

namespace {

/// ssim()'s checks, then mean_ssim over the two images (`columns`, where given, sized to the valid width).
double checked_ssim(const GreyImage& a, const GreyImage& b, const SsimConfig& c, std::vector<double>* columns) {
  if (a.width != b.width || a.height != b.height)
    throw InvalidArgument("ssim", "image sizes differ (" + std::to_string(a.width) + "x" + std::to_string(a.height) + " and " +
                                      std::to_string(b.width) + "x" + std::to_string(b.height) + ")");
  const std::vector<double> k = kernel(c);
  const int window = int(k.size());
  if (a.width < window || a.height < window)
    throw InvalidArgument("ssim", "images of " + std::to_string(a.width) + "x" + std::to_string(a.height) + " are smaller than the " +
                                      std::to_string(window) + "x" + std::to_string(window) + " window");
  // scikit-image: sample covariance (NP / (NP - 1)) in its default mode, population covariance with Gaussian weights.
  const double np = double(window) * double(window);
  if (columns) columns->resize(std::size_t(a.width - window + 1));
  return mean_ssim(a.pixels.data(), b.pixels.data(), a.width, a.height, k, c.mode == SsimMode::skimage ? np / (np - 1.0) : 1.0, c.k1 * c.k1,
                   c.k2 * c.k2, columns ? columns->data() : nullptr);
}

}  // namespace

double ssim(const GreyImage& a, const GreyImage& b, const SsimConfig& c) { return checked_ssim(a, b, c, nullptr); }

SsimProfile ssim_profile(const GreyImage& a, const GreyImage& b, const SsimConfig& c) {
  SsimProfile profile;
  profile.ssim = checked_ssim(a, b, c, &profile.columns);
  return profile;
}

}  // namespace vemx::memory
