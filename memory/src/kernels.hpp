#pragma once
// Hand-written loops over raw float buffers for the ConvLSTM's small per-step work, where one torch call
// per elementwise op costs more than the arithmetic (DESIGN.md). Torch-free, so they compile in a moment.
// Images are channels-last: a pixel's channels are contiguous, pixels row by row.

#include <cstdint>

// Each kernel is compiled for AVX-512, AVX2 and the baseline, the best chosen when the program loads: the
// build targets the baseline x86-64, whose SSE2 would leave most of the vector units idle.
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__)
#define VEMX_VECTOR_KERNEL __attribute__((target_clones("arch=x86-64-v4", "arch=x86-64-v3", "default")))
#else
#define VEMX_VECTOR_KERNEL
#endif

namespace vemx::memory::kernels {

/// C = A B + beta C on row-major matrices (A [m][k], or [k][m] where `transpose_a`; B [k][n], or [n][k]
/// where `transpose_b`; C [m][n]), by oneDNN's sgemm: its AVX-512 kernels, about twice the speed of the
/// OpenBLAS build torch's matrix products use here, and without torch's per-call dispatch.
void matmul(bool transpose_a, bool transpose_b, std::int64_t m, std::int64_t n, std::int64_t k, const float* a, const float* b, float beta, float* c);

/// The k x k neighbourhoods of every pixel of an image [height * width][channels] as the rows of
/// `columns` [height * width][k * k * channels], in (ky, kx, channel) order; zeros outside the image
/// (padding k / 2, as the cell's convolution has it).
void im2col(const float* image, int height, int width, int channels, int kernel, float* columns);

/// The adjoint of im2col: `image` [height * width][channels] is overwritten with the sum, over every
/// pixel's neighbourhood, of its share of `columns`.
void col2im(const float* columns, int height, int width, int channels, int kernel, float* image);

/// One LSTM update at `pixels` positions of `channels` channels. `gates` [pixels][4 * channels] holds the
/// pre-activations of the input, forget and output gates and the candidate, in that order; they are
/// replaced by their activations (sigmoid, sigmoid, sigmoid, tanh), which the backward pass needs.
/// `cell_prev` null is the zero state. Writes the new cell state and the hidden state, [pixels][channels].
void lstm_update(float* gates, const float* cell_prev, float* cell, float* hidden, std::int64_t pixels, int channels);

/// The backward pass of lstm_update at one step. `gates` holds the activations lstm_update left, `cell`
/// its new cell state, `cell_prev` null the zero state. The loss's gradient on the hidden state is
/// `output_grad` (from the layers above) plus `recurrent_grad` (from the next step; null: none);
/// `cell_grad` holds the gradient on the cell state from the next step (zeros at the last) and is replaced
/// by the gradient on `cell_prev`. Writes the gradient on the pre-activations, [pixels][4 * channels].
void lstm_update_backward(const float* gates, const float* cell_prev, const float* cell, const float* output_grad, const float* recurrent_grad,
                          float* cell_grad, float* gates_grad, std::int64_t pixels, int channels);

/// Which rows channel_norm reads and writes. upscale 1: rows in place. upscale r > 1, a pixel shuffle fused
/// in: the input holds `samples` images of height x width pixels with r * r rows each, (dy, dx) in row-major
/// order, and row (y, x, dy, dx) goes to pixel (y * r + dy, x * r + dx) of the output's (height * r) x
/// (width * r) images.
struct RowLayout {
  std::int64_t samples;
  int height, width, upscale;
  std::int64_t rows() const { return samples * height * width * upscale * upscale; }
};

/// Layer normalisation over the `channels` contiguous values of each row (biased variance, `epsilon` inside
/// the root, then `weight` and `bias` per channel), followed by a ReLU where `relu`, the rows laid out as
/// `layout` says. Writes `out` and each input row's mean and reciprocal standard deviation, which the
/// backward pass needs.
void channel_norm(const float* x, const float* weight, const float* bias, float epsilon, bool relu, float* out, float* mean, float* rstd,
                  const RowLayout& layout, int channels);

/// The backward pass of channel_norm: `out` is its output (the ReLU's mask), `out_grad` the loss's
/// gradient on it, both in the output's layout. Writes the gradient on x; adds those on weight and bias.
void channel_norm_backward(const float* x, const float* weight, const float* mean, const float* rstd, bool relu, const float* out,
                           const float* out_grad, float* x_grad, float* weight_grad, float* bias_grad, const RowLayout& layout, int channels);

/// One Adam step on n parameters, in the order torch::optim::Adam takes it (no weight decay, no AMSGrad):
/// the moments' running averages, then param -= step_size * exp_avg / (sqrt(exp_avg_sq) /
/// sqrt_bias_correction2 + epsilon), where step_size is the learning rate over the first bias correction.
void adam_step(float* param, const float* grad, float* exp_avg, float* exp_avg_sq, std::int64_t n, float beta1, float beta2, float step_size,
               float sqrt_bias_correction2, float epsilon);

}  // namespace vemx::memory::kernels
