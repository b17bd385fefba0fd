// Per-frame tracking of coloured dots in their windows: the compiled twin of the tracking path
// of drake_vs/dots.py (DotDetector.detect with every dot tracked in a window).
//
// It computes, for each dot, exactly what dots.py's _find_dot and _measure_blob compute when the
// dot is found valid, with the same float32 arithmetic in the same order, so that the centroids
// and areas are the Python path's to the last bit:
//
// * the colour classification's (n, 3) @ (3, 2 + N) float32 matmul is OpenBLAS's sgemm, which
//   accumulates each 3-term dot product as fma(b, P2, fma(g, P1, r * P0));
// * the 1-D float32 dot products (numpy's @ on vectors) are OpenBLAS's x86-64 sdot: 64-element
//   blocks in four 16-lane FMA accumulators, then 32-element blocks in four 8-lane ones, folded
//   lane-wise, the rest accumulated in double (see sdot below);
// * float32 sums are numpy's: a whole-array or inner-axis sum is numpy's pairwise summation
//   (8 accumulators, blocks of 128) from 0, a sum over the outer axis adds the rows in order.
//
// Anything else (no candidate blob, two candidates, a blob at the border or the window edge,
// a merge, an area jump, a zero area) is reported as "not tracked" and the caller runs the
// Python reference for that dot, which then also writes the reason.  Full-frame searches
// (first frame, re-acquisition) stay in Python.
//
// Where the time goes (5 dots of radius 12 at 640 x 480: ~8,500 window pixels per dot, ~500 of
// them dot-coloured): the integer chroma prefilter streams over the window's rows first (16
// 4-byte pixels per AVX2 step; the image's cache misses overlap), the float classification runs
// only on the pixels that pass it (8 at a time, gathered), the blob search on runs of colour k,
// the measurement on the blob's padded crop only (in 8- or 32-lane vectors), and the next
// dot's window is fetched into the cache meanwhile.  Each lane computes what the scalar
// expression would: vectorizing changes no rounding.
//
// Compile with -ffp-contract=off: the float expressions here must round as written.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <vector>

// The tracker's code is compiled for x86-64 CPUs with AVX2 and FMA (x86-64-v3: every x86-64
// CPU with FMA since 2013): the std::fma calls it makes on purpose become single instructions
// instead of calls into libm (fma is exactly rounded either way), and its 8-lane loops use
// 256-bit integer and float registers.  Callers must check tracker_supported() before
// constructing a DotTracker (the Python path runs elsewhere, with the same results).
#if defined(__x86_64__) && defined(__GNUC__)
#define DRAKE_VS_DOTS_FMA_TARGET 1
#include <immintrin.h>
#pragma GCC push_options
#pragma GCC target("avx2,fma")
#endif

namespace drake_vs_kernels {
namespace dots {

// OpenBLAS's sdot (x86-64, AVX-512 build) as numpy calls it: float32 vectors, result rounded
// to float32.
inline float sdot(long n, const float* x, const float* y) {
  double dot = 0.0;
  float block_dot = 0.0f;
  const long n32 = n & ~31L;
  if (n32) {
    float acc[4][8] = {};
    long i = 0;
    const long n64 = n32 & ~63L;
    if (n64) {
      float wide[4][16] = {};
      for (; i < n64; i += 64)
        for (int j = 0; j < 4; ++j)
          for (int l = 0; l < 16; ++l) wide[j][l] = std::fma(x[i + 16 * j + l], y[i + 16 * j + l], wide[j][l]);
      for (int j = 0; j < 4; ++j)
        for (int l = 0; l < 8; ++l) acc[j][l] = wide[j][l] + wide[j][l + 8];
    }
    for (; i < n32; i += 32)
      for (int j = 0; j < 4; ++j)
        for (int l = 0; l < 8; ++l) acc[j][l] = std::fma(x[i + 8 * j + l], y[i + 8 * j + l], acc[j][l]);
    float a[8], h[4];
    for (int l = 0; l < 8; ++l) a[l] = ((acc[0][l] + acc[1][l]) + acc[2][l]) + acc[3][l];
    for (int l = 0; l < 4; ++l) h[l] = a[l] + a[l + 4];
    const float g0 = h[0] + h[1], g1 = h[2] + h[3];
    block_dot = g0 + g1;
  }
  for (long i = n32; i < n; ++i) {
    const float p = y[i] * x[i];
    dot += static_cast<double>(p);
  }
  dot += static_cast<double>(block_dot);
  return static_cast<float>(dot);
}

// numpy's pairwise summation of n float32 values at the given stride.
inline float pairwise_sum(const float* a, long n, long stride) {
  if (n < 8) {
    float res = -0.0f;
    for (long i = 0; i < n; ++i) res += a[i * stride];
    return res;
  }
  if (n <= 128) {
    float r[8];
    for (int j = 0; j < 8; ++j) r[j] = a[j * stride];
    long i = 8;
    for (; i < n - (n % 8); i += 8)
      for (int j = 0; j < 8; ++j) r[j] += a[(i + j) * stride];
    float res = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]));
    for (; i < n; ++i) res += a[i * stride];
    return res;
  }
  long n2 = n / 2;
  n2 -= n2 % 8;
  return pairwise_sum(a, n2, stride) + pairwise_sum(a + n2 * stride, n - n2, stride);
}

// pairwise_sum at stride 1, its 8 accumulators as one 8-lane vector (the same additions).
inline float pairwise_sum_contiguous(const float* a, long n) {
  typedef float v8f __attribute__((vector_size(32)));
  if (n < 8) {
    float res = -0.0f;
    for (long i = 0; i < n; ++i) res += a[i];
    return res;
  }
  if (n <= 128) {
    v8f r, x;
    std::memcpy(&r, a, sizeof r);
    long i = 8;
    for (; i < n - (n % 8); i += 8) {
      std::memcpy(&x, a + i, sizeof x);
      r += x;
    }
    float res = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]));
    for (; i < n; ++i) res += a[i];
    return res;
  }
  long n2 = n / 2;
  n2 -= n2 % 8;
  return pairwise_sum_contiguous(a, n2) + pairwise_sum_contiguous(a + n2, n - n2);
}

// numpy's float32 add.reduce over n values: the identity 0, plus the pairwise sum.
inline float numpy_sum(const float* a, long n, long stride = 1) {
  float out = 0.0f;
  out += stride == 1 ? pairwise_sum_contiguous(a, n) : pairwise_sum(a, n, stride);
  return out;
}

struct TrackerParams {
  float min_saturation = 0.35f;  // as float32, what numpy multiplies the float32 maxima by
  float min_value = 40.0f;
  float cos_tolerance = 0.0f;  // cos(hue_tolerance), as float32
  int prefilter = 14;          // max(1, floor(min_saturation * min_value)), on max - min
  double min_area = 10.0, max_area = 40000.0;
  int edge_band = 2, border_margin = 2, merge_distance = 2;
  double max_area_change = 2.0;
  double window_radius_factor = 3.0, window_margin = 8.0;
  int pad() const { return edge_band + std::max(merge_distance, 2) + 1; }
  // The largest distance to the blob the measurement asks about (at most 254: see DotTracker).
  int reach() const { return std::max(merge_distance, edge_band + 2); }
};

// An (H, W, C) uint8 image, C >= 3, at any strides (bytes, possibly negative).
struct ImageView {
  const std::uint8_t* data;
  long H, W, C;
  long row_stride, pixel_stride, channel_stride;
  const std::uint8_t* at(long r, long c) const { return data + r * row_stride + c * pixel_stride; }
  // Whether the rows can be read 4 bytes per pixel (RGBA, or RGB pixels 4 bytes apart).
  bool four_byte_pixels() const { return pixel_stride == 4 && channel_stride == 1; }
};

// A C-contiguous (H, W, C) image.
inline ImageView contiguous_image(const std::uint8_t* data, long H, long W, long C) {
  return ImageView{data, H, W, C, W * C, C, 1};
}

struct DotResult {
  bool tracked = false;  // false: not tracked here (the Python reference decides)
  double u = 0.0, v = 0.0, area = 0.0;
};

// Whether the RGB of every pixel of row r equals that of pixel (0, 0).
inline bool row_is_uniform(const ImageView& im, long r) {
  const std::uint8_t* first = im.at(0, 0);
  const std::uint8_t* px = im.at(r, 0);
  const long cs = im.channel_stride;
  const int R = first[0], G = first[cs], B = first[2 * cs];
  bool same = true;
  for (long c = 0; c < im.W; ++c, px += im.pixel_stride) same &= (px[0] == R) & (px[cs] == G) & (px[2 * cs] == B);
  return same;
}

// 8-lane vectors (GCC vector extensions: AVX on x86-64, pairs of NEON registers elsewhere).
// Every lane computes what the scalar code would, in the same order.
typedef float v8f __attribute__((vector_size(32)));
typedef int v8i __attribute__((vector_size(32)));

// A vector V from (to) memory at p, unaligned.
template <class V, class T>
inline V load_vector(const T* p) {
  V v;
  std::memcpy(&v, p, sizeof v);
  return v;
}
template <class V, class T>
inline void store_vector(T* p, V v) {
  std::memcpy(p, &v, sizeof v);
}
// 8 bytes widened to 8 ints (unsigned, signed); the lanes of a comparison's result as bits.
inline v8i load_u8(const std::uint8_t* p) {
#ifdef DRAKE_VS_DOTS_FMA_TARGET
  return reinterpret_cast<v8i>(_mm256_cvtepu8_epi32(_mm_loadl_epi64(reinterpret_cast<const __m128i*>(p))));
#else
  return v8i{p[0], p[1], p[2], p[3], p[4], p[5], p[6], p[7]};
#endif
}
inline v8i load_s8(const std::int8_t* p) {
#ifdef DRAKE_VS_DOTS_FMA_TARGET
  return reinterpret_cast<v8i>(_mm256_cvtepi8_epi32(_mm_loadl_epi64(reinterpret_cast<const __m128i*>(p))));
#else
  return v8i{p[0], p[1], p[2], p[3], p[4], p[5], p[6], p[7]};
#endif
}
inline unsigned lane_bits(v8i mask) {
#ifdef DRAKE_VS_DOTS_FMA_TARGET
  return static_cast<unsigned>(_mm256_movemask_ps(reinterpret_cast<__m256>(mask)));
#else
  unsigned bits = 0;
  for (int l = 0; l < 8; ++l) bits |= (mask[l] != 0) << l;
  return bits;
#endif
}
inline v8f fma8(v8f a, v8f b, v8f c) {
#ifdef DRAKE_VS_DOTS_FMA_TARGET
  return reinterpret_cast<v8f>(_mm256_fmadd_ps(reinterpret_cast<__m256>(a), reinterpret_cast<__m256>(b),
                                               reinterpret_cast<__m256>(c)));
#else
  v8f r;
  for (int l = 0; l < 8; ++l) r[l] = std::fma(a[l], b[l], c[l]);
  return r;
#endif
}
inline long round_up8(long n) { return (n + 7) & ~7L; }
inline v8f splat(float x) { return v8f{x, x, x, x, x, x, x, x}; }
inline v8i splat(int x) { return v8i{x, x, x, x, x, x, x, x}; }

// The constants of the per-pixel colour test (dots.py's _classify).
struct Classifier {
  const float* P;  // 3 x (2 + n), row-major
  int n;
  float min_value, min_saturation, cos_tolerance;
  double cos2;  // cos_tolerance^2, exact

  // The label of a pixel whose chroma passed the integer prefilter: -1 or the nearest hue.
  int pixel(int R, int G, int B) const {
    const int mx = std::max(std::max(R, G), B);
    const int chroma = mx - std::min(std::min(R, G), B);
    const float mxs = static_cast<float>(mx);
    if (!(mxs >= min_value && static_cast<float>(chroma) >= min_saturation * mxs)) return -1;
    const int m = 2 + n;
    const float *P0 = P, *P1 = P + m, *P2 = P + 2 * m;
    const float fr = static_cast<float>(R), fg = static_cast<float>(G), fb = static_cast<float>(B);
    const float x0 = std::fma(fb, P2[0], std::fma(fg, P1[0], fr * P0[0]));
    const float x1 = std::fma(fb, P2[1], std::fma(fg, P1[1], fr * P0[1]));
    int best = 0;
    float xb = std::fma(fb, P2[2], std::fma(fg, P1[2], fr * P0[2]));
    for (int j = 1; j < n; ++j) {
      const float x = std::fma(fb, P2[2 + j], std::fma(fg, P1[2 + j], fr * P0[2 + j]));
      if (x > xb) xb = x, best = j;
    }
    return hue_within(x0, x1, xb) ? best : -1;
  }

  // xb >= cos_tolerance * hypotf(x0, x1), decided without hypotf unless it is close: the
  // float32 product is within 3 ulps of cos * |(x0, x1)|, far inside the 1e-5 margin.
  bool hue_within(float x0, float x1, float xb) const {
    if (xb < 0.0f) return false;
    const double lhs = static_cast<double>(xb) * xb;
    const double rhs = cos2 * (static_cast<double>(x0) * x0 + static_cast<double>(x1) * x1);
    if (lhs > rhs * (1.0 + 1e-5)) return true;
    if (lhs < rhs * (1.0 - 1e-5)) return false;
    return xb >= cos_tolerance * std::hypot(x0, x1);
  }
};

#ifdef DRAKE_VS_DOTS_FMA_TARGET
// For each 8-bit mask, the indices of its set bits, in order (AVX2 left-packing).
struct LeftPack {
  alignas(32) int index[256][8];
  constexpr LeftPack() : index() {
    for (int m = 0; m < 256; ++m)
      for (int l = 0, k = 0; l < 8; ++l)
        if (m >> l & 1) index[m][k++] = l;
  }
};
inline constexpr LeftPack left_pack{};

// One bit per pixel of 8 4-byte pixels: whether the chroma (max - min of the first three
// bytes) is >= the threshold (pre in every byte).
inline unsigned chroma_at_least(__m256i v, __m256i threshold) {
  const __m256i g = _mm256_srli_epi32(v, 8), b = _mm256_srli_epi32(v, 16);
  const __m256i mx = _mm256_max_epu8(_mm256_max_epu8(v, g), b);
  const __m256i chroma = _mm256_sub_epi8(mx, _mm256_min_epu8(_mm256_min_epu8(v, g), b));
  // Byte 0 of each pixel holds its chroma; chroma >= pre (unsigned) <=> max(chroma, pre) == chroma.
  const __m256i ok = _mm256_cmpeq_epi8(_mm256_max_epu8(chroma, threshold), chroma);
  return static_cast<unsigned>(_mm256_movemask_ps(_mm256_castsi256_ps(_mm256_slli_epi32(ok, 24))));
}

// Appends to cols the columns c + l of the set bits l of mask (8 entries written).
inline int* append_columns(int* cols, long c, unsigned mask) {
  const __m256i lanes = _mm256_add_epi32(_mm256_set1_epi32(static_cast<int>(c)), _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7));
  const __m256i order = _mm256_load_si256(reinterpret_cast<const __m256i*>(left_pack.index[mask]));
  _mm256_storeu_si256(reinterpret_cast<__m256i*>(cols), _mm256_permutevar8x32_epi32(lanes, order));
  return cols + __builtin_popcount(mask);
}

// The columns c in [c0, c1) of a row of 4-byte pixels px whose chroma (max - min of the first
// three bytes) is >= pre, appended to cols (which must have room for 8 more); returns the new
// end.
inline int* prefilter_avx2(const std::uint8_t* px, long c0, long c1, int pre, int* cols) {
  const __m256i threshold = _mm256_set1_epi8(static_cast<char>(pre));
  long c = c0;
  for (; c + 16 <= c1; c += 16, px += 64) {
    const unsigned lo = chroma_at_least(_mm256_loadu_si256(reinterpret_cast<const __m256i*>(px)), threshold);
    const unsigned hi = chroma_at_least(_mm256_loadu_si256(reinterpret_cast<const __m256i*>(px + 32)), threshold);
    if (lo | hi) cols = append_columns(append_columns(cols, c, lo), c + 8, hi);
  }
  if (c + 8 <= c1) {
    const unsigned m = chroma_at_least(_mm256_loadu_si256(reinterpret_cast<const __m256i*>(px)), threshold);
    if (m) cols = append_columns(cols, c, m);
    c += 8, px += 32;
  }
  if (c < c1 && c1 - c0 >= 8) {  // the last 8 pixels again, those already seen masked off
    const long start = c1 - 8;
    unsigned m = chroma_at_least(_mm256_loadu_si256(reinterpret_cast<const __m256i*>(px - 4 * (c - start))), threshold);
    m &= ~((1u << (c - start)) - 1u);
    return m ? append_columns(cols, start, m) : cols;
  }
  for (; c < c1; ++c, px += 4) {
    const int R = px[0], G = px[1], B = px[2];
    if (std::max(std::max(R, G), B) - std::min(std::min(R, G), B) >= pre) *cols++ = static_cast<int>(c);
  }
  return cols;
}

// Classifier::pixel on the 4-byte pixels at base + offsets[i] (bytes), i < count, 8 at a time,
// into out[i] (count rounded up to a multiple of 8: offsets and out must hold that many, the
// extra offsets valid ones).
inline void classify_avx2(const Classifier& k, const std::uint8_t* base, const int* offsets, long count, int* out) {
  const int m = 2 + k.n;
  const float *P0 = k.P, *P1 = k.P + m, *P2 = k.P + 2 * m;
  const __m256i byte = _mm256_set1_epi32(0xFF);
  const __m256 min_value = _mm256_set1_ps(k.min_value), min_saturation = _mm256_set1_ps(k.min_saturation);
  const __m256d cos2 = _mm256_set1_pd(k.cos2), above = _mm256_set1_pd(1.0 + 1e-5), below = _mm256_set1_pd(1.0 - 1e-5);
  auto project = [&](__m256 r, __m256 g, __m256 b, int j) {
    return _mm256_fmadd_ps(b, _mm256_set1_ps(P2[j]), _mm256_fmadd_ps(g, _mm256_set1_ps(P1[j]),
                                                                      _mm256_mul_ps(r, _mm256_set1_ps(P0[j]))));
  };
  for (long i = 0; i < count; i += 8) {
    const __m256i idx = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(offsets + i));
    const __m256i px = _mm256_i32gather_epi32(reinterpret_cast<const int*>(base), idx, 1);
    const __m256i R = _mm256_and_si256(px, byte), G = _mm256_and_si256(_mm256_srli_epi32(px, 8), byte),
                  B = _mm256_and_si256(_mm256_srli_epi32(px, 16), byte);
    const __m256i mx = _mm256_max_epi32(_mm256_max_epi32(R, G), B);
    const __m256i mn = _mm256_min_epi32(_mm256_min_epi32(R, G), B);
    const __m256 mxs = _mm256_cvtepi32_ps(mx), chroma = _mm256_cvtepi32_ps(_mm256_sub_epi32(mx, mn));
    const __m256 fr = _mm256_cvtepi32_ps(R), fg = _mm256_cvtepi32_ps(G), fb = _mm256_cvtepi32_ps(B);
    const __m256 x0 = project(fr, fg, fb, 0), x1 = project(fr, fg, fb, 1);
    __m256 xb = project(fr, fg, fb, 2);
    __m256i best = _mm256_setzero_si256();
    for (int j = 1; j < k.n; ++j) {
      const __m256 x = project(fr, fg, fb, 2 + j);
      const __m256 gt = _mm256_cmp_ps(x, xb, _CMP_GT_OQ);
      xb = _mm256_blendv_ps(xb, x, gt);
      best = _mm256_blendv_epi8(best, _mm256_set1_epi32(j), _mm256_castps_si256(gt));
    }
    const __m256 ok = _mm256_and_ps(
        _mm256_and_ps(_mm256_cmp_ps(mxs, min_value, _CMP_GE_OQ),
                      _mm256_cmp_ps(chroma, _mm256_mul_ps(min_saturation, mxs), _CMP_GE_OQ)),
        _mm256_cmp_ps(xb, _mm256_setzero_ps(), _CMP_GE_OQ));
    unsigned yes = 0, no = 0;
    for (int half = 0; half < 2; ++half) {
      const __m128 b4 = half ? _mm256_extractf128_ps(xb, 1) : _mm256_castps256_ps128(xb);
      const __m128 a4 = half ? _mm256_extractf128_ps(x0, 1) : _mm256_castps256_ps128(x0);
      const __m128 c4 = half ? _mm256_extractf128_ps(x1, 1) : _mm256_castps256_ps128(x1);
      const __m256d bd = _mm256_cvtps_pd(b4), ad = _mm256_cvtps_pd(a4), cd = _mm256_cvtps_pd(c4);
      const __m256d lhs = _mm256_mul_pd(bd, bd);
      const __m256d rhs = _mm256_mul_pd(cos2, _mm256_add_pd(_mm256_mul_pd(ad, ad), _mm256_mul_pd(cd, cd)));
      yes |= static_cast<unsigned>(_mm256_movemask_pd(_mm256_cmp_pd(lhs, _mm256_mul_pd(rhs, above), _CMP_GT_OQ)))
             << (4 * half);
      no |= static_cast<unsigned>(_mm256_movemask_pd(_mm256_cmp_pd(lhs, _mm256_mul_pd(rhs, below), _CMP_LT_OQ)))
            << (4 * half);
    }
    const unsigned pass = static_cast<unsigned>(_mm256_movemask_ps(ok));
    const __m256i lane = _mm256_setr_epi32(1, 2, 4, 8, 16, 32, 64, 128);
    const __m256i take =
        _mm256_cmpeq_epi32(_mm256_and_si256(_mm256_set1_epi32(static_cast<int>(pass & yes)), lane), lane);
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(out + i), _mm256_blendv_epi8(_mm256_set1_epi32(-1), best, take));
    // Too close to call with the margin: the scalar test, hypotf included.
    for (unsigned close = pass & ~yes & ~no & 0xFFu; close; close &= close - 1) {
      const int l = __builtin_ctz(close);
      alignas(32) float a[8], c[8], b[8];
      alignas(32) int labels[8];
      _mm256_store_ps(a, x0), _mm256_store_ps(c, x1), _mm256_store_ps(b, xb);
      _mm256_store_si256(reinterpret_cast<__m256i*>(labels), best);
      out[i + l] = k.hue_within(a[l], c[l], b[l]) ? labels[l] : -1;
    }
  }
}
#endif

class DotTracker {
 public:
  // projection: 3 x (2 + N) float32, row-major (dots.py's _hue_projection).
  // Distances to the blob are held in bytes: params.reach() <= max_reach.
  static constexpr int max_reach = 254;

  DotTracker(std::vector<float> projection, int num_dots, TrackerParams params)
      : P_(std::move(projection)), n_(num_dots), p_(params) {
    const double c = static_cast<double>(p_.cos_tolerance);
    classifier_ = Classifier{P_.data(), n_, p_.min_value, p_.min_saturation, p_.cos_tolerance, c * c};
  }
  DotTracker(const DotTracker& other) : DotTracker(other.P_, other.n_, other.p_) {}
  DotTracker& operator=(const DotTracker&) = delete;

  int num_dots() const { return n_; }
  const TrackerParams& params() const { return p_; }

  // dots.py's tracking_windows for one dot valid at the previous frame, centroid (u, v) and
  // area in px: (r0, r1, c0, c1), half-open, clipped to the image.  False (no window) for a
  // non-finite centroid or window size (the caller's Python then decides).
  bool window(double u, double v, double area, long H, long W, long out[4]) const {
    const double half = std::ceil(p_.window_radius_factor * std::sqrt(area / 3.141592653589793) + p_.window_margin);
    if (!(std::isfinite(half) && std::isfinite(u) && std::isfinite(v))) return false;
    auto clip = [](double x, long hi) { return static_cast<long>(std::min(std::max(x, 0.0), static_cast<double>(hi))); };
    out[0] = clip(std::floor(v - half), H);
    out[1] = clip(std::ceil(v + half) + 1.0, H);
    out[2] = clip(std::floor(u - half), W);
    out[3] = clip(std::ceil(u + half) + 1.0, W);
    return true;
  }

  // Colour labels of image rows [r0, r1) x columns [c0, c1) into out (row-major), as
  // dots.py's _classify: -1 or the index of the nearest dot hue.
  void classify(const ImageView& im, long r0, long r1, long c0, long c1, std::int8_t* out) {
    const long w = c1 - c0;
    if (w <= 0 || r1 <= r0) return;
    std::memset(out, 0xFF, static_cast<size_t>((r1 - r0) * w));
    classify_region(im, r0, r1, c0, c1);
    for (long r = r0; r < r1; ++r, out += w)
      for (long i = row_begin_[r - r0]; i < row_begin_[r - r0 + 1]; ++i)
        out[cand_col_[i] - c0] = static_cast<std::int8_t>(cand_label_[i]);
  }

  // Dot k in its tracking window [r0, r1) x [c0, c1) (clipped to the image, non-empty),
  // prev_area its area at the previous frame (NaN or <= 0: no area-jump test).  next_window,
  // if given, is the (r0, r1, c0, c1) of the next dot the caller tracks: its pixels are
  // fetched into the cache while this dot is measured (a frame just rendered or copied is
  // mostly not in the cache; this saves about a sixth of such a frame).
  DotResult track(const ImageView& im, int k, long r0, long r1, long c0, long c1, double prev_area,
                  const long* next_window = nullptr) {
    DotResult res;
    const long H = im.H, W = im.W;
    if (r0 >= r1 || c0 >= c1) return res;
    const int pad = p_.pad();
    // The labels of the window, and the runs of colour k in it (row-major).  The Python path
    // labels the window grown by the measurement's padding: the padding is labelled below
    // where the blob's crop reaches into it.
    classify_region(im, r0, r1, c0, c1);
    if (next_window) prefetch(im, next_window);
    const long wstride = (c1 - c0 + 31) & ~31L;  // window label rows, padded with -1
    window_labels_.resize(static_cast<size_t>((r1 - r0) * wstride));
    std::memset(window_labels_.data(), 0xFF, window_labels_.size());
    for (long r = r0, i = 0; r < r1; ++r) {
      std::int8_t* row = window_labels_.data() + (r - r0) * wstride;
      for (const long end = row_begin_[r - r0 + 1]; i < end; ++i) row[cand_col_[i] - c0] = static_cast<std::int8_t>(cand_label_[i]);
    }
    find_runs(k, r0, r1, c0, wstride);

    // 8-connected components of colour k in the window (union-find on the runs); exactly one
    // may pass the area test.
    const long blob_root = single_candidate();
    if (blob_root < 0) return res;  // lost, ambiguous, or only too small / too large blobs
    long br0 = std::numeric_limits<long>::max(), br1 = -1, bc0 = std::numeric_limits<long>::max(), bc1 = -1;
    blob_.clear();
    for (size_t i = 0; i < runs_.size(); ++i)
      if (root_[i] == blob_root) {
        const Run& q = runs_[i];
        blob_.push_back(q);
        br0 = std::min(br0, q.r), br1 = std::max(br1, q.r + 1), bc0 = std::min(bc0, q.c0), bc1 = std::max(bc1, q.c1);
      }
    const long m = p_.border_margin;
    if (br0 < m || bc0 < m || br1 > H - m || bc1 > W - m) return res;  // at the image border
    if ((br0 == r0 && r0 > 0) || (bc0 == c0 && c0 > 0) || (br1 == r1 && r1 < H) || (bc1 == c1 && c1 < W))
      return res;  // at the window's edge

    // The blob's padded crop, h x w, held in rows of ws (a multiple of 8) entries whose extra
    // ones are outside everything (label -1, distance far, weight 0).
    const long pr0 = std::max(br0 - pad, 0L), pr1 = std::min(br1 + pad, H);
    const long pc0 = std::max(bc0 - pad, 0L), pc1 = std::min(bc1 + pad, W);
    const long h = pr1 - pr0, w = pc1 - pc0, ws = round_up8(w), hws = h * ws;
    const size_t n_pad = static_cast<size_t>(hws);
    inside_.resize(n_pad);
    std::memset(inside_.data(), 0, n_pad);
    crop_labels_.resize(n_pad);
    std::memset(crop_labels_.data(), 0xFF, n_pad);
    // The crop's labels: the window's, then those of the parts of the crop outside the window.
    const long mr0 = std::max(pr0, r0), mr1 = std::min(pr1, r1);
    const long mc0 = std::max(pc0, c0), mc1 = std::min(pc1, c1);
    for (long r = mr0; r < mr1; ++r)
      std::memcpy(&crop_labels_[static_cast<size_t>((r - pr0) * ws + (mc0 - pc0))],
                  &window_labels_[static_cast<size_t>((r - r0) * wstride + (mc0 - c0))], static_cast<size_t>(mc1 - mc0));
    crop_labels(im, pr0, pc0, ws, pr0, r0, pc0, pc1);
    crop_labels(im, pr0, pc0, ws, r1, pr1, pc0, pc1);
    crop_labels(im, pr0, pc0, ws, mr0, mr1, pc0, c0);
    crop_labels(im, pr0, pc0, ws, mr0, mr1, c1, pc1);
    crop_pixels(im, pr0, pc0, h, w, ws);
    long count = 0;
    for (const Run& q : blob_) {
      std::memset(&inside_[static_cast<size_t>((q.r - pr0) * ws + (q.c0 - pc0))], 1, static_cast<size_t>(q.c1 - q.c0));
      count += q.c1 - q.c0;
    }
    chessboard_distance(pr0, pc0, h, w, ws);
    // The merge test's count (3 or more pixels of other colours within merge_distance), the
    // support (blob + edge band) and the ring (the 2 pixels beyond, as histograms of R, G, B),
    // less foreign pixels (other colours, other blobs of this one), and the blob's colour sums.
    const int eb = p_.edge_band;
    support_.resize(n_pad);
    std::memset(ring_hist_, 0, sizeof ring_hist_);
    long ring_size = 0;
    const v8i byte = splat(0xFF);
    v8i near = {}, sums[3] = {};
    for (long i = 0; i < hws; i += 8) {
      const size_t at = static_cast<size_t>(i);
      const v8i d = load_u8(&dist_[at]);
      const v8i lab = load_s8(&crop_labels_[at]);
      const v8i labelled = lab >= 0, blob = load_u8(&inside_[at]) != 0;
      const v8i kept = ~(labelled & ~blob);
      near += (d <= p_.merge_distance) & labelled & (lab != k);
      store_vector(&support_[at], (d <= eb) & kept);
      const v8i px = load_vector<v8i>(&pixels_[at]);
      for (unsigned ring = lane_bits((d > eb) & (d <= eb + 2) & kept); ring; ring &= ring - 1) {
        const std::uint32_t q = static_cast<std::uint32_t>(pixels_[at + static_cast<size_t>(__builtin_ctz(ring))]);
        ++ring_hist_[0][q & 0xFF], ++ring_hist_[1][(q >> 8) & 0xFF], ++ring_hist_[2][(q >> 16) & 0xFF];
        ++ring_size;
      }
      sums[0] += blob & px & byte;
      sums[1] += blob & (px >> 8) & byte;
      sums[2] += blob & (px >> 16) & byte;
    }
    if (p_.merge_distance > 0) {
      long hits = 0;
      for (int l = 0; l < 8; ++l) hits -= near[l];
      if (hits >= 3) return res;
    }
    long sum[3] = {0, 0, 0};
    for (int ch = 0; ch < 3; ++ch)
      for (int l = 0; l < 8; ++l) sum[ch] += sums[ch][l];
    weights_pad_.resize(n_pad);
    std::memset(weights_pad_.data(), 0, n_pad * sizeof(float));
    bool coverage = false;
    if (ring_size) {
      float D[3], B[3];
      const long half = ring_size / 2;
      for (int ch = 0; ch < 3; ++ch) {
        // comp_flat @ pixels / comp_flat.sum(): integer sums, exact in float32 (< 2^24).
        D[ch] = static_cast<float>(sum[ch]) / static_cast<float>(count);
        // np.partition(ring, half)[half]: the smallest value with more than `half` ring values
        // at or below it, i.e. the largest with at least ring_size - half at or above it (the
        // plate is light: from the top is the shorter walk).
        int value = 255;
        for (long above = ring_hist_[ch][255]; above < ring_size - half; above += ring_hist_[ch][--value]) {
        }
        B[ch] = static_cast<float>(value);
      }
      const double dd = sdot(3, D, D), db = sdot(3, D, B), bb = sdot(3, B, B);
      const double det = dd * bb - db * db;
      if (det > 1e-6 * std::pow(dd + bb, 2.0)) {
        const float fbb = static_cast<float>(bb), fdb = static_cast<float>(db), fdd = static_cast<float>(dd);
        const float fdet = static_cast<float>(det);
        v8f M[3][2];
        for (int ch = 0; ch < 3; ++ch) {
          const float a0 = fbb * D[ch], a1 = fdb * B[ch];
          const float b0 = fdd * B[ch], b1 = fdb * D[ch];
          M[ch][0] = splat((a0 - a1) / fdet);
          M[ch][1] = splat((b0 - b1) / fdet);
        }
        const v8f floor_ab = splat(static_cast<float>(1e-6)), zero = splat(0.0f), one = splat(1.0f);
        for (long i = 0; i < hws; i += 8) {
          const v8i px = load_vector<v8i>(&pixels_[static_cast<size_t>(i)]);
          const v8f r = __builtin_convertvector(px & byte, v8f);
          const v8f g = __builtin_convertvector((px >> 8) & byte, v8f);
          const v8f b = __builtin_convertvector((px >> 16) & byte, v8f);
          const v8f s0 = fma8(b, M[2][0], fma8(g, M[1][0], r * M[0][0]));
          const v8f s1 = fma8(b, M[2][1], fma8(g, M[1][1], r * M[0][1]));
          const v8f t = s0 + s1;
          const v8f alpha = s0 / (t < floor_ab ? floor_ab : t);
          const v8f low = alpha < zero ? zero : alpha;       // std::max(alpha, 0)
          const v8f clipped = one < low ? one : low;          // std::min(., 1)
          const v8f weight = alpha != alpha ? alpha : clipped;  // NaN stays NaN
          store_vector(&weights_pad_[static_cast<size_t>(i)], load_vector<v8i>(&support_[static_cast<size_t>(i)]) != 0 ? weight : zero);
        }
        coverage = true;
      }
    }
    if (!coverage)
      for (long i = 0; i < hws; ++i) weights_pad_[i] = inside_[i] ? 1.0f : 0.0f;
    weights_.resize(static_cast<size_t>(h * w));
    for (long r = 0; r < h; ++r)
      std::memcpy(&weights_[static_cast<size_t>(r * w)], &weights_pad_[static_cast<size_t>(r * ws)],
                  static_cast<size_t>(w) * sizeof(float));
    const double area = static_cast<double>(numpy_sum(weights_.data(), h * w));
    if (!(area != 0.0)) return res;  // Python raises ZeroDivisionError: let it
    // weights.sum(axis=0): rows added in order (numpy's pairwise sum for a single column).
    sums_.resize(static_cast<size_t>(ws));
    float* col_sums = sums_.data();
    if (w == 1) {
      col_sums[0] = numpy_sum(weights_.data(), h, 1);
    } else {
      std::memcpy(col_sums, weights_pad_.data(), static_cast<size_t>(ws) * sizeof(float));
      for (long r = 1; r < h; ++r)
        for (long c = 0; c < ws; c += 8)
          store_vector(col_sums + c, load_vector<v8f>(col_sums + c) + load_vector<v8f>(&weights_pad_[static_cast<size_t>(r * ws + c)]));
    }
    row_sums_.resize(static_cast<size_t>(h));
    for (long r = 0; r < h; ++r) row_sums_[r] = numpy_sum(&weights_[static_cast<size_t>(r * w)], w);
    if (ramp_.size() < static_cast<size_t>(std::max(h, w))) {
      ramp_.resize(static_cast<size_t>(std::max(h, w)));
      for (size_t i = 0; i < ramp_.size(); ++i) ramp_[i] = static_cast<float>(i);
    }
    const double u = static_cast<double>(sdot(w, col_sums, ramp_.data())) / area;
    const double v = static_cast<double>(sdot(h, row_sums_.data(), ramp_.data())) / area;
    if (std::isfinite(prev_area) && prev_area > 0) {
      const double ratio = area / prev_area;
      if (!(1.0 / p_.max_area_change <= ratio && ratio <= p_.max_area_change)) return res;  // area jump
    }
    res.tracked = true;
    res.u = static_cast<double>(pc0) + u;
    res.v = static_cast<double>(pr0) + v;
    res.area = area;
    return res;
  }

 private:
  struct Run {
    long r, c0, c1;  // row r, columns [c0, c1)
  };

  // Fetches the pixels of window (r0, r1, c0, c1) (clipped to the image) into the L2 cache,
  // unless there are more than would fit there.
  // (Inline: a call to a function doing nothing but prefetch would be deleted as without effect.)
  __attribute__((always_inline)) static void prefetch(const ImageView& im, const long* window) {
    const long r0 = std::max(window[0], 0L), r1 = std::min(window[1], im.H);
    const long c0 = std::max(window[2], 0L), c1 = std::min(window[3], im.W);
    if (c0 >= c1 || r0 >= r1 || (r1 - r0) * (c1 - c0) * std::abs(im.pixel_stride) > (256L << 10)) return;
    for (long r = r0; r < r1; ++r) {
      const char* a = reinterpret_cast<const char*>(im.at(r, c0));
      const char* b = reinterpret_cast<const char*>(im.at(r, c1 - 1));
      if (b < a) std::swap(a, b);  // negative strides
      for (const char* q = a; q < b + 64; q += 64) __builtin_prefetch(q, 0, 2);
    }
  }

  // Classifies the pixels of rows [r0, r1) x columns [c0, c1) that pass the integer chroma
  // prefilter (a necessary condition for a label; the others are -1): for row r, candidates
  // i in [row_begin_[r - r0], row_begin_[r - r0 + 1]), in column order, of column cand_col_[i]
  // and label cand_label_[i].  The prefilter first streams over all the rows (the image's
  // cache misses then overlap), then the candidates are classified 8 at a time.
  void classify_region(const ImageView& im, long r0, long r1, long c0, long c1) {
    const long w = c1 - c0, rows = r1 - r0;
    const size_t need = static_cast<size_t>(rows * w + 16);
    if (cand_col_.size() < need) cand_col_.resize(need), cand_off_.resize(need), cand_label_.resize(need);
    row_begin_.resize(static_cast<size_t>(rows + 1));
    int* cols = cand_col_.data();
    const int pre = p_.prefilter;
    long n = 0;
#ifdef DRAKE_VS_DOTS_FMA_TARGET
    const long rs = im.row_stride;
    const bool offsets_fit = (rows + 1) * std::abs(rs) + 4 * im.W < (1L << 31);
    if (im.four_byte_pixels() && offsets_fit) {
      // An RGB view 4 bytes a pixel would read its last pixel's 4th byte, past the pixel data:
      // that column is tested byte by byte, and classified apart.
      const bool last_apart = im.C < 4 && c1 == im.W;
      const long vector_end = last_apart ? c1 - 1 : c1;
      int* offsets = cand_off_.data();
      for (long r = r0; r < r1; ++r) {
        row_begin_[r - r0] = n;
        const long start = n;
        if (vector_end > c0) n = prefilter_avx2(im.at(r, c0), c0, vector_end, pre, cols + n) - cols;
        const v8i row_offset = splat(static_cast<int>((r - r0) * rs));
        for (long i = start; i < n; i += 8)  // up to 7 entries past n, rewritten later
          store_vector(offsets + i, row_offset + (load_vector<v8i>(cols + i) << 2));
        if (last_apart) {
          const std::uint8_t* q = im.at(r, c1 - 1);
          if (std::max(std::max(q[0], q[1]), q[2]) - std::min(std::min(q[0], q[1]), q[2]) >= pre) {
            cols[n] = static_cast<int>(c1 - 1);
            offsets[n++] = 0;  // a valid pixel, reclassified below
          }
        }
      }
      row_begin_[rows] = n;
      if (n) {
        for (long i = n; i < round_up8(n); ++i) offsets[i] = offsets[n - 1];
        classify_avx2(classifier_, im.at(r0, 0), offsets, n, cand_label_.data());
      }
      if (last_apart)
        for (long r = r0; r < r1; ++r) {
          const long i = row_begin_[r - r0 + 1] - 1;
          if (i >= row_begin_[r - r0] && cols[i] == c1 - 1) {
            const std::uint8_t* q = im.at(r, c1 - 1);
            cand_label_[i] = classifier_.pixel(q[0], q[1], q[2]);
          }
        }
      return;
    }
#endif
    const long ps = im.pixel_stride, cs = im.channel_stride;
    for (long r = r0; r < r1; ++r) {
      row_begin_[r - r0] = n;
      const std::uint8_t* px = im.at(r, c0);
      for (long c = c0; c < c1; ++c, px += ps) {
        const int R = px[0], G = px[cs], B = px[2 * cs];
        if (std::max(std::max(R, G), B) - std::min(std::min(R, G), B) >= pre) {
          cols[n] = static_cast<int>(c);
          cand_label_[n++] = classifier_.pixel(R, G, B);
        }
      }
    }
    row_begin_[rows] = n;
  }

  // crop_labels_ (rows of ws from image row pr0, column pc0) of rows [a, b) x columns [ca, cb),
  // a region outside the window, classified here.
  void crop_labels(const ImageView& im, long pr0, long pc0, long ws, long a, long b, long ca, long cb) {
    if (a >= b || ca >= cb) return;
    classify_region(im, a, b, ca, cb);
    for (long r = a, i = 0; r < b; ++r) {
      std::int8_t* out = crop_labels_.data() + (r - pr0) * ws;
      for (const long end = row_begin_[r - a + 1]; i < end; ++i) out[cand_col_[i] - pc0] = static_cast<std::int8_t>(cand_label_[i]);
    }
  }

  // runs_: the runs of label k in window_labels_ (rows [r0, r1) of wstride, a multiple of 32,
  // from column c0; -1 past the window's width), row-major.
  void find_runs(int k, long r0, long r1, long c0, long wstride) {
    runs_.clear();
    for (long r = r0; r < r1; ++r) {
      const std::int8_t* row = &window_labels_[static_cast<size_t>((r - r0) * wstride)];
      std::uint32_t before = 0;  // whether the column before the chunk is k
      long start = 0;
      for (long c = 0; c < wstride; c += 32) {
        std::uint32_t m = 0;
#ifdef DRAKE_VS_DOTS_FMA_TARGET
        m = static_cast<std::uint32_t>(_mm256_movemask_epi8(_mm256_cmpeq_epi8(
            _mm256_loadu_si256(reinterpret_cast<const __m256i*>(row + c)), _mm256_set1_epi8(static_cast<char>(k)))));
#else
        for (int l = 0; l < 32; ++l) m |= static_cast<std::uint32_t>(row[c + l] == k) << l;
#endif
        const std::uint32_t shifted = (m << 1) | before;  // bit l: column l - 1 is k
        // A run starts where k follows not-k, and ends (exclusive) where not-k follows k.
        const std::uint32_t starts = m & ~shifted, ends = ~m & shifted;
        for (std::uint32_t events = starts | ends; events; events &= events - 1) {
          const long at = c + __builtin_ctz(events);
          if (starts & (events & -events)) start = at;
          else runs_.push_back(Run{r, c0 + start, c0 + at});
        }
        before = m >> 31;
      }
      if (before) runs_.push_back(Run{r, c0 + start, c0 + wstride});
    }
  }

  // pixels_ (h rows of ws): the crop's pixels from (pr0, pc0), R | G << 8 | B << 16, 0 past
  // its width.
  void crop_pixels(const ImageView& im, long pr0, long pc0, long h, long w, long ws) {
    pixels_.resize(static_cast<size_t>(h * ws));
    int* out = pixels_.data();
#ifdef DRAKE_VS_DOTS_FMA_TARGET
    // Masked loads of 8 pixels stop at the crop's width (an RGB view 4 bytes a pixel: not up to
    // the image's last column, whose 4th byte is past the pixel data).
    if (im.four_byte_pixels() && (im.C >= 4 || pc0 + w < im.W)) {
      const __m256i lane = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
      const __m256i rgb = _mm256_set1_epi32(0xFFFFFF);
      for (long r = 0; r < h; ++r) {
        const int* row = reinterpret_cast<const int*>(im.at(pr0 + r, pc0));
        for (long c = 0; c < ws; c += 8, out += 8) {
          const __m256i mask = _mm256_cmpgt_epi32(_mm256_set1_epi32(static_cast<int>(w - c)), lane);
          _mm256_storeu_si256(reinterpret_cast<__m256i*>(out),
                              _mm256_and_si256(_mm256_maskload_epi32(row + c, mask), rgb));
        }
      }
      return;
    }
#endif
    const long cs = im.channel_stride, ps = im.pixel_stride;
    for (long r = 0; r < h; ++r, out += ws) {
      const std::uint8_t* px = im.at(pr0 + r, pc0);
      for (long c = 0; c < w; ++c, px += ps) out[c] = px[0] | px[cs] << 8 | px[2 * cs] << 16;
      for (long c = w; c < ws; ++c) out[c] = 0;
    }
  }

  // The one component of runs_ whose pixel count is in [min_area, max_area] (its root in
  // root_), or -1 when there are none or several.
  long single_candidate() {
    const size_t n = runs_.size();
    root_.resize(n);
    auto find = [&](long i) {
      while (root_[i] != i) i = root_[i] = root_[root_[i]];
      return i;
    };
    size_t prev_begin = 0, prev_end = 0, row_begin = 0;
    long row = -2;
    size_t p = 0;
    for (size_t i = 0; i < n; ++i) {
      const Run& q = runs_[i];
      if (q.r != row) {
        if (q.r == row + 1) prev_begin = row_begin, prev_end = i;
        else prev_begin = prev_end = i;
        row_begin = i, row = q.r, p = prev_begin;
      }
      root_[i] = static_cast<long>(i);
      // Runs of the row above that end before this one starts touch no later run either.
      while (p < prev_end && runs_[p].c1 < q.c0) ++p;
      for (size_t j = p; j < prev_end && runs_[j].c0 <= q.c1; ++j) {
        const long a = find(static_cast<long>(i)), b = find(static_cast<long>(j));
        if (a != b) root_[std::max(a, b)] = std::min(a, b);
      }
    }
    counts_.assign(n, 0);
    for (size_t i = 0; i < n; ++i) {
      root_[i] = find(static_cast<long>(i));
      counts_[root_[i]] += runs_[i].c1 - runs_[i].c0;
    }
    long found = -1;
    for (size_t i = 0; i < n; ++i) {
      if (root_[i] != static_cast<long>(i)) continue;
      const double size = static_cast<double>(counts_[i]);
      if (size >= p_.min_area && size <= p_.max_area) {
        if (found >= 0) return -1;  // ambiguous
        found = static_cast<long>(i);
      }
    }
    return found;
  }

  // dist_ (h rows of ws): the chessboard distance of each crop pixel to the blob (blob_),
  // exact up to the largest distance the measurement asks about, larger beyond it.  Separable:
  // the distance along the row to the blob's runs, then the smallest max(|dr|, that) over the
  // rows within that distance.
  void chessboard_distance(long pr0, long pc0, long h, long w, long ws) {
    typedef std::uint8_t v32u8 __attribute__((vector_size(32)));
    const int reach = p_.reach();
    const std::uint8_t far = static_cast<std::uint8_t>(reach + 1);
    // 32 bytes of slack past the rows, far: the flat loops below run in steps of 32.
    const size_t n = static_cast<size_t>(h * ws), slack = 32;
    row_dist_.resize(n + slack);
    std::memset(row_dist_.data(), far, n + slack);
    for (const Run& q : blob_) {
      std::uint8_t* d = &row_dist_[static_cast<size_t>((q.r - pr0) * ws)];
      const long a = q.c0 - pc0, b = q.c1 - pc0;
      for (long c = std::max(0L, a - reach); c < a; ++c) d[c] = std::min(d[c], static_cast<std::uint8_t>(a - c));
      for (long c = a; c < b; ++c) d[c] = 0;
      for (long c = b; c < std::min(w, b + reach); ++c) d[c] = std::min(d[c], static_cast<std::uint8_t>(c - b + 1));
    }
    dist_.resize(n + slack);
    std::memcpy(dist_.data(), row_dist_.data(), n + slack);
    // Rows r and r + dr see each other at distance max(dr, their row distance); as flat arrays,
    // row r + dr is dr * ws further.  Past the last row the row distances are far: no change.
    for (int dr = 1; dr <= reach && dr < h; ++dr) {
      v32u8 step;
      std::memset(&step, dr, sizeof step);
      const long shift = dr * ws, len = (h - dr) * ws;
      std::uint8_t* d = dist_.data();
      const std::uint8_t* from = row_dist_.data();
      for (long i = 0; i < len; i += 32) {
        const v32u8 below = load_vector<v32u8>(from + i + shift), above = load_vector<v32u8>(from + i);
        const v32u8 to_up = below > step ? below : step, to_down = above > step ? above : step;
        const v32u8 up = load_vector<v32u8>(d + i);
        store_vector(d + i, to_up < up ? to_up : up);
        const v32u8 down = load_vector<v32u8>(d + i + shift);
        store_vector(d + i + shift, to_down < down ? to_down : down);
      }
    }
  }


  std::vector<float> P_;
  int n_;
  TrackerParams p_;
  Classifier classifier_;
  // Scratch, reused between calls.
  std::vector<std::int8_t> window_labels_, crop_labels_;
  std::vector<int> cand_col_, cand_off_, cand_label_, support_;
  std::vector<long> row_begin_;
  std::vector<Run> runs_, blob_;
  std::vector<long> root_, counts_;
  std::vector<std::uint8_t> inside_;
  std::vector<int> pixels_;
  std::vector<std::uint8_t> row_dist_, dist_;
  int ring_hist_[3][256];
  std::vector<float> weights_pad_, weights_, sums_, row_sums_, ramp_;
};

}  // namespace dots
}  // namespace drake_vs_kernels

#ifdef DRAKE_VS_DOTS_FMA_TARGET
#pragma GCC pop_options
#endif

namespace drake_vs_kernels {
namespace dots {

// Whether this CPU runs the tracker's code (AVX2 and FMA on x86-64; always elsewhere).
inline bool tracker_supported() {
#ifdef DRAKE_VS_DOTS_FMA_TARGET
  return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
#else
  return true;
#endif
}

}  // namespace dots
}  // namespace drake_vs_kernels
