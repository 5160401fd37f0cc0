#include "kernels.hpp"

#include <oneapi/dnnl/dnnl.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <stdexcept>
#include <string>

namespace vemx::memory::kernels {

namespace {

// The helpers are always inlined, so that each kernel's AVX-512 and AVX2 copies compile them for their own
// instruction set rather than call a baseline copy.
#define VEMX_INLINE [[gnu::always_inline]] inline

/// e^x within 2 ulp for x in [-87, 88] (clamped outside), branch-free so that loops over it vectorise: the
/// Cephes polynomial on x - n ln 2, scaled by 2^n built in the exponent bits.
VEMX_INLINE float exp_vectorisable(float x) {
  x = std::min(std::max(x, -87.0f), 88.0f);
  constexpr float kRoundingShift = 12582912.0f;  // 1.5 * 2^23: adding it rounds to an integer in the low bits
  const float shifted = x * 1.44269504088896341f + kRoundingShift;
  const float n = shifted - kRoundingShift;
  const float r = (x - n * 0.693359375f) - n * -2.12194440e-4f;  // ln 2 in two parts, for the exact reduction
  float p = 1.9875691500e-4f;
  p = p * r + 1.3981999507e-3f;
  p = p * r + 8.3334519073e-3f;
  p = p * r + 4.1665795894e-2f;
  p = p * r + 1.6666665459e-1f;
  p = p * r + 5.0000001201e-1f;
  p = p * r * r + r + 1.0f;
  const std::int32_t exponent = (std::bit_cast<std::int32_t>(shifted) - std::bit_cast<std::int32_t>(kRoundingShift) + 127) << 23;
  return p * std::bit_cast<float>(exponent);
}

/// The sum of n values in kLanes interleaved partial sums, the order a vector unit adds them in (a
/// plain loop would not vectorise: float addition is not associative).
constexpr int kLanes = 16;
VEMX_INLINE float lane_sum(const float* __restrict v, int n) {
  float partial[kLanes] = {};
  int j = 0;
  for (; j + kLanes <= n; j += kLanes)
    for (int l = 0; l < kLanes; ++l) partial[l] += v[j + l];
  for (int l = 0; j < n; ++j, ++l) partial[l] += v[j];
  float total = 0.0f;
  for (float p : partial) total += p;
  return total;
}

VEMX_INLINE float sigmoid(float x) { return 1.0f / (1.0f + exp_vectorisable(-x)); }
VEMX_INLINE float tanh(float x) { return 2.0f / (1.0f + exp_vectorisable(-2.0f * x)) - 1.0f; }

}  // namespace

void matmul(bool transpose_a, bool transpose_b, std::int64_t m, std::int64_t n, std::int64_t k, const float* a, const float* b, float beta,
            float* c) {
  const dnnl_status_t status =
      dnnl_sgemm(transpose_a ? 'T' : 'N', transpose_b ? 'T' : 'N', m, n, k, 1.0f, a, transpose_a ? m : k, b, transpose_b ? k : n, beta, c, n);
  if (status != dnnl_success) throw std::runtime_error("dnnl_sgemm failed with status " + std::to_string(int(status)));
}

void im2col(const float* image, int height, int width, int channels, int kernel, float* columns) {
  const int pad = kernel / 2;
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x)
      for (int ky = 0; ky < kernel; ++ky)
        for (int kx = 0; kx < kernel; ++kx, columns += channels) {
          const int sy = y + ky - pad, sx = x + kx - pad;
          if (sy < 0 || sy >= height || sx < 0 || sx >= width)
            std::fill(columns, columns + channels, 0.0f);
          else
            std::copy_n(image + (std::int64_t(sy) * width + sx) * channels, channels, columns);
        }
}

VEMX_VECTOR_KERNEL void col2im(const float* columns, int height, int width, int channels, int kernel, float* image) {
  const int pad = kernel / 2;
  std::fill(image, image + std::int64_t(height) * width * channels, 0.0f);
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x)
      for (int ky = 0; ky < kernel; ++ky)
        for (int kx = 0; kx < kernel; ++kx, columns += channels) {
          const int sy = y + ky - pad, sx = x + kx - pad;
          if (sy < 0 || sy >= height || sx < 0 || sx >= width) continue;
          float* target = image + (std::int64_t(sy) * width + sx) * channels;
          for (int c = 0; c < channels; ++c) target[c] += columns[c];
        }
}

namespace {

/// One pixel's update; `has_prev` a template argument so that the loop has no branch to vectorise around.
template <bool has_prev>
VEMX_INLINE void lstm_update_pixel(float* __restrict gates, const float* __restrict cell_prev, float* __restrict cell, float* __restrict hidden,
                                   int C) {
  for (int j = 0; j < C; ++j) {
    const float i = sigmoid(gates[j]), f = sigmoid(gates[C + j]), o = sigmoid(gates[2 * C + j]), candidate = tanh(gates[3 * C + j]);
    const float c = has_prev ? f * cell_prev[j] + i * candidate : i * candidate;
    gates[j] = i, gates[C + j] = f, gates[2 * C + j] = o, gates[3 * C + j] = candidate;
    cell[j] = c;
    hidden[j] = o * tanh(c);
  }
}

template <bool has_prev, bool has_recurrent>
VEMX_INLINE void lstm_update_backward_pixel(const float* __restrict gates, const float* __restrict cell_prev, const float* __restrict cell,
                                            const float* __restrict output_grad, const float* __restrict recurrent_grad, float* __restrict cell_grad,
                                            float* __restrict gates_grad, int C) {
  for (int j = 0; j < C; ++j) {
    const float i = gates[j], f = gates[C + j], o = gates[2 * C + j], candidate = gates[3 * C + j];
    const float dh = has_recurrent ? output_grad[j] + recurrent_grad[j] : output_grad[j];
    const float tc = tanh(cell[j]);
    const float dc = cell_grad[j] + dh * o * (1.0f - tc * tc);
    const float df = has_prev ? dc * cell_prev[j] : 0.0f;
    gates_grad[j] = dc * candidate * i * (1.0f - i);
    gates_grad[C + j] = df * f * (1.0f - f);
    gates_grad[2 * C + j] = dh * tc * o * (1.0f - o);
    gates_grad[3 * C + j] = dc * i * (1.0f - candidate * candidate);
    cell_grad[j] = dc * f;
  }
}

}  // namespace

VEMX_VECTOR_KERNEL void lstm_update(float* gates, const float* cell_prev, float* cell, float* hidden, std::int64_t pixels, int channels) {
  const int C = channels;
  for (std::int64_t p = 0; p < pixels; ++p) {
    const std::int64_t k = p * C;
    if (cell_prev != nullptr)
      lstm_update_pixel<true>(gates + 4 * k, cell_prev + k, cell + k, hidden + k, C);
    else
      lstm_update_pixel<false>(gates + 4 * k, nullptr, cell + k, hidden + k, C);
  }
}

VEMX_VECTOR_KERNEL void lstm_update_backward(const float* gates, const float* cell_prev, const float* cell, const float* output_grad,
                                             const float* recurrent_grad, float* cell_grad, float* gates_grad, std::int64_t pixels, int channels) {
  const int C = channels;
  for (std::int64_t p = 0; p < pixels; ++p) {
    const std::int64_t k = p * C;
    const float* prev = cell_prev != nullptr ? cell_prev + k : nullptr;
    const float* recurrent = recurrent_grad != nullptr ? recurrent_grad + k : nullptr;
    auto step = [&]<bool has_prev, bool has_recurrent> {
      lstm_update_backward_pixel<has_prev, has_recurrent>(gates + 4 * k, prev, cell + k, output_grad + k, recurrent, cell_grad + k,
                                                          gates_grad + 4 * k, C);
    };
    if (prev != nullptr && recurrent != nullptr)
      step.template operator()<true, true>();
    else if (prev != nullptr)
      step.template operator()<true, false>();
    else if (recurrent != nullptr)
      step.template operator()<false, true>();
    else
      step.template operator()<false, false>();
  }
}

namespace {

/// The output row of input row r (RowLayout).
VEMX_INLINE std::int64_t output_row(std::int64_t r, const RowLayout& layout) {
  const int u = layout.upscale;
  if (u == 1) return r;
  const std::int64_t sub = r % (u * u), pixel = r / (u * u);
  const std::int64_t x = pixel % layout.width, y = (pixel / layout.width) % layout.height, n = pixel / (std::int64_t(layout.width) * layout.height);
  return (n * layout.height * u + y * u + sub / u) * (std::int64_t(layout.width) * u) + x * u + sub % u;
}

}  // namespace

VEMX_VECTOR_KERNEL void channel_norm(const float* __restrict x, const float* __restrict weight, const float* __restrict bias, float epsilon,
                                     bool relu, float* __restrict out_rows, float* __restrict mean, float* __restrict rstd, const RowLayout& layout,
                                     int channels) {
  const int C = channels;
  const std::int64_t rows = layout.rows();
  for (std::int64_t r = 0; r < rows; ++r, x += C) {
    float* __restrict out = out_rows + output_row(r, layout) * C;
    const float m = lane_sum(x, C) / float(C);
    for (int j = 0; j < C; ++j) out[j] = (x[j] - m) * (x[j] - m);  // the squared deviations, summed next
    const float s = 1.0f / std::sqrt(lane_sum(out, C) / float(C) + epsilon);
    for (int j = 0; j < C; ++j) {
      const float y = (x[j] - m) * s * weight[j] + bias[j];
      out[j] = relu ? std::max(y, 0.0f) : y;
    }
    mean[r] = m;
    rstd[r] = s;
  }
}

VEMX_VECTOR_KERNEL void channel_norm_backward(const float* __restrict x, const float* __restrict weight, const float* __restrict mean,
                                              const float* __restrict rstd, bool relu, const float* __restrict out_rows,
                                              const float* __restrict out_grad_rows, float* __restrict x_grad, float* __restrict weight_grad,
                                              float* __restrict bias_grad, const RowLayout& layout, int channels) {
  const int C = channels;
  const std::int64_t rows = layout.rows();
  for (std::int64_t r = 0; r < rows; ++r, x += C, x_grad += C) {
    const std::int64_t o = output_row(r, layout) * C;
    const float* __restrict out = out_rows + o, * __restrict out_grad = out_grad_rows + o;
    const float m = mean[r], s = rstd[r];
    // x_grad first holds the gradient on the normalised values, then its product with them, for the two means.
    for (int j = 0; j < C; ++j) {
      const float dy = relu && !(out[j] > 0.0f) ? 0.0f : out_grad[j];
      const float normalised = (x[j] - m) * s;
      weight_grad[j] += dy * normalised;
      bias_grad[j] += dy;
      x_grad[j] = dy * weight[j];
    }
    const float mean_grad = lane_sum(x_grad, C) / float(C);
    for (int j = 0; j < C; ++j) x_grad[j] *= (x[j] - m) * s;
    const float mean_grad_normalised = lane_sum(x_grad, C) / float(C);
    for (int j = 0; j < C; ++j) {
      const float dy = relu && !(out[j] > 0.0f) ? 0.0f : out_grad[j];
      const float normalised = (x[j] - m) * s;
      x_grad[j] = s * (dy * weight[j] - mean_grad - normalised * mean_grad_normalised);
    }
  }
}

VEMX_VECTOR_KERNEL void adam_step(float* __restrict param, const float* __restrict grad, float* __restrict exp_avg, float* __restrict exp_avg_sq,
                                  std::int64_t n, float beta1, float beta2, float step_size, float sqrt_bias_correction2, float epsilon) {
  const float keep1 = 1.0f - beta1, keep2 = 1.0f - beta2;
  for (std::int64_t i = 0; i < n; ++i) {
    const float g = grad[i];
    const float m = exp_avg[i] * beta1 + keep1 * g;
    const float v = exp_avg_sq[i] * beta2 + keep2 * g * g;
    exp_avg[i] = m;
    exp_avg_sq[i] = v;
    param[i] += -step_size * (m / (std::sqrt(v) / sqrt_bias_correction2 + epsilon));
  }
}

}  // namespace vemx::memory::kernels
