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
// Compile with -ffp-contract=off: the float expressions here must round as written.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

// The tracker's code is compiled for CPUs with FMA (x86-64): the std::fma calls it makes on
// purpose then become single instructions instead of calls into libm (about 10% of a frame;
// the results are the same, fma being exactly rounded either way).  Callers must check
// tracker_supported() before constructing a DotTracker.
#if defined(__x86_64__) && defined(__GNUC__)
#define DRAKE_VS_DOTS_FMA_TARGET 1
#pragma GCC push_options
#pragma GCC target("fma")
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

// numpy's float32 add.reduce over n values: the identity 0, plus the pairwise sum.
inline float numpy_sum(const float* a, long n, long stride = 1) {
  float out = 0.0f;
  out += pairwise_sum(a, n, stride);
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
  int pad() const { return edge_band + std::max(merge_distance, 2) + 1; }
};

// An (H, W, C) uint8 image, C >= 3, C-contiguous.
struct ImageView {
  const std::uint8_t* data;
  long H, W, C;
  const std::uint8_t* at(long r, long c) const { return data + (r * W + c) * C; }
};

struct DotResult {
  bool tracked = false;  // false: not tracked here (the Python reference decides)
  double u = 0.0, v = 0.0, area = 0.0;
};

class DotTracker {
 public:
  // projection: 3 x (2 + N) float32, row-major (dots.py's _hue_projection).
  DotTracker(std::vector<float> projection, int num_dots, TrackerParams params)
      : P_(std::move(projection)), n_(num_dots), p_(params) {}

  int num_dots() const { return n_; }

  // Colour labels of image rows [r0, r1) x columns [c0, c1) into out (row-major), as
  // dots.py's _classify: -1 or the index of the nearest dot hue.
  void classify(const ImageView& im, long r0, long r1, long c0, long c1, std::int8_t* out) const {
    const int m = 2 + n_;
    const float* P0 = P_.data();
    const float* P1 = P0 + m;
    const float* P2 = P1 + m;
    float X[2 + 128];
    for (long r = r0; r < r1; ++r) {
      const std::uint8_t* px = im.at(r, c0);
      for (long c = c0; c < c1; ++c, px += im.C, ++out) {
        const int R = px[0], G = px[1], B = px[2];
        const int mx = std::max(std::max(R, G), B);
        const int chroma = mx - std::min(std::min(R, G), B);
        *out = -1;
        if (chroma < p_.prefilter) continue;
        const float fr = static_cast<float>(R), fg = static_cast<float>(G), fb = static_cast<float>(B);
        for (int j = 0; j < m; ++j) X[j] = std::fma(fb, P2[j], std::fma(fg, P1[j], fr * P0[j]));
        int best = 0;
        for (int j = 1; j < n_; ++j)
          if (X[2 + j] > X[2 + best]) best = j;
        const float mxs = static_cast<float>(mx);
        if (mxs >= p_.min_value && static_cast<float>(chroma) >= p_.min_saturation * mxs &&
            X[2 + best] >= p_.cos_tolerance * std::hypot(X[0], X[1]))
          *out = static_cast<std::int8_t>(best);
      }
    }
  }

  // Dot k in its tracking window [r0, r1) x [c0, c1) (clipped to the image, non-empty),
  // prev_area its area at the previous frame (NaN or <= 0: no area-jump test).
  DotResult track(const ImageView& im, int k, long r0, long r1, long c0, long c1, double prev_area) {
    DotResult res;
    const long H = im.H, W = im.W;
    if (r0 >= r1 || c0 >= c1) return res;
    const int pad = p_.pad();
    // Labels of the window grown by the measurement's padding (what the Python path classifies).
    const long lr0 = std::max(r0 - pad, 0L), lr1 = std::min(r1 + pad, H);
    const long lc0 = std::max(c0 - pad, 0L), lc1 = std::min(c1 + pad, W);
    const long lw = lc1 - lc0;
    labels_.resize(static_cast<size_t>((lr1 - lr0) * lw));
    classify(im, lr0, lr1, lc0, lc1, labels_.data());
    auto label = [&](long r, long c) { return labels_[(r - lr0) * lw + (c - lc0)]; };

    // 8-connected components of colour k in the window; exactly one may pass the area test.
    const long wh = r1 - r0, ww = c1 - c0;
    seen_.assign(static_cast<size_t>(wh * ww), 0);
    long candidates = 0;
    std::vector<long>& blob = blob_;
    blob.clear();
    for (long r = r0; r < r1; ++r) {
      for (long c = c0; c < c1; ++c) {
        const long idx = (r - r0) * ww + (c - c0);
        if (seen_[idx] || label(r, c) != k) continue;
        // Flood fill from (r, c).
        comp_.clear();
        stack_.clear();
        stack_.push_back(idx);
        seen_[idx] = 1;
        while (!stack_.empty()) {
          const long q = stack_.back();
          stack_.pop_back();
          comp_.push_back(q);
          const long qr = q / ww, qc = q % ww;
          for (long dr = -1; dr <= 1; ++dr) {
            const long nr = qr + dr;
            if (nr < 0 || nr >= wh) continue;
            for (long dc = -1; dc <= 1; ++dc) {
              const long nc = qc + dc;
              if (nc < 0 || nc >= ww) continue;
              const long ni = nr * ww + nc;
              if (!seen_[ni] && label(r0 + nr, c0 + nc) == k) {
                seen_[ni] = 1;
                stack_.push_back(ni);
              }
            }
          }
        }
        const double count = static_cast<double>(comp_.size());
        if (count >= p_.min_area && count <= p_.max_area) {
          if (++candidates > 1) return res;  // ambiguous
          blob.swap(comp_);
        }
      }
    }
    if (candidates != 1) return res;  // lost, or only too small / too large blobs
    long br0 = wh, br1 = -1, bc0 = ww, bc1 = -1;
    for (long q : blob) {
      const long qr = q / ww, qc = q % ww;
      br0 = std::min(br0, qr), br1 = std::max(br1, qr), bc0 = std::min(bc0, qc), bc1 = std::max(bc1, qc);
    }
    br0 += r0, br1 += r0 + 1, bc0 += c0, bc1 += c0 + 1;
    const long m = p_.border_margin;
    if (br0 < m || bc0 < m || br1 > H - m || bc1 > W - m) return res;  // at the image border
    if ((br0 == r0 && r0 > 0) || (bc0 == c0 && c0 > 0) || (br1 == r1 && r1 < H) || (bc1 == c1 && c1 < W))
      return res;  // at the window's edge

    // The blob in its padded crop.
    const long pr0 = std::max(br0 - pad, 0L), pr1 = std::min(br1 + pad, H);
    const long pc0 = std::max(bc0 - pad, 0L), pc1 = std::min(bc1 + pad, W);
    const long h = pr1 - pr0, w = pc1 - pc0, hw = h * w;
    inside_.assign(static_cast<size_t>(hw), 0);
    for (long q : blob) inside_[(r0 + q / ww - pr0) * w + (c0 + q % ww - pc0)] = 1;
    // Chessboard distance to the blob (two-pass chamfer with unit weights: exact).
    const int far = 1 << 29;
    dist_.resize(static_cast<size_t>(hw));
    for (long i = 0; i < hw; ++i) dist_[i] = inside_[i] ? 0 : far;
    for (long r = 0; r < h; ++r)
      for (long c = 0; c < w; ++c) {
        int& d = dist_[r * w + c];
        if (r > 0) {
          if (c > 0) d = std::min(d, dist_[(r - 1) * w + c - 1] + 1);
          d = std::min(d, dist_[(r - 1) * w + c] + 1);
          if (c + 1 < w) d = std::min(d, dist_[(r - 1) * w + c + 1] + 1);
        }
        if (c > 0) d = std::min(d, dist_[r * w + c - 1] + 1);
      }
    for (long r = h - 1; r >= 0; --r)
      for (long c = w - 1; c >= 0; --c) {
        int& d = dist_[r * w + c];
        if (r + 1 < h) {
          if (c + 1 < w) d = std::min(d, dist_[(r + 1) * w + c + 1] + 1);
          d = std::min(d, dist_[(r + 1) * w + c] + 1);
          if (c > 0) d = std::min(d, dist_[(r + 1) * w + c - 1] + 1);
        }
        if (c + 1 < w) d = std::min(d, dist_[r * w + c + 1] + 1);
      }
    // Merge test: 3 or more pixels of other colours within merge_distance.
    if (p_.merge_distance > 0) {
      long near = 0;
      for (long r = 0; r < h; ++r)
        for (long c = 0; c < w; ++c) {
          const int lab = label(pr0 + r, pc0 + c);
          if (dist_[r * w + c] <= p_.merge_distance && lab >= 0 && lab != k) ++near;
        }
      if (near >= 3) return res;
    }
    // Support (blob + edge band) and ring (the 2 pixels beyond), less foreign pixels.
    const int eb = p_.edge_band;
    support_.assign(static_cast<size_t>(hw), 0);
    for (int ch = 0; ch < 3; ++ch) ring_[ch].clear();
    long sum[3] = {0, 0, 0}, count = 0;
    pixels_.resize(static_cast<size_t>(3 * hw));
    for (long r = 0; r < h; ++r)
      for (long c = 0; c < w; ++c) {
        const long i = r * w + c;
        const std::uint8_t* px = im.at(pr0 + r, pc0 + c);
        for (int ch = 0; ch < 3; ++ch) pixels_[3 * i + ch] = static_cast<float>(px[ch]);
        const bool foreign = label(pr0 + r, pc0 + c) >= 0 && !inside_[i];
        if (foreign) continue;
        const int d = dist_[i];
        if (d <= eb) support_[i] = 1;
        else if (d <= eb + 2)
          for (int ch = 0; ch < 3; ++ch) ring_[ch].push_back(px[ch]);
        if (inside_[i]) {
          ++count;
          for (int ch = 0; ch < 3; ++ch) sum[ch] += px[ch];
        }
      }
    weights_.assign(static_cast<size_t>(hw), 0.0f);
    bool coverage = false;
    const size_t ring_size = ring_[0].size();
    if (ring_size) {
      float D[3], B[3];
      const size_t half = ring_size / 2;
      for (int ch = 0; ch < 3; ++ch) {
        // comp_flat @ pixels / comp_flat.sum(): integer sums, exact in float32 (< 2^24).
        D[ch] = static_cast<float>(sum[ch]) / static_cast<float>(count);
        std::nth_element(ring_[ch].begin(), ring_[ch].begin() + half, ring_[ch].end());
        B[ch] = static_cast<float>(ring_[ch][half]);
      }
      const double dd = sdot(3, D, D), db = sdot(3, D, B), bb = sdot(3, B, B);
      const double det = dd * bb - db * db;
      if (det > 1e-6 * std::pow(dd + bb, 2.0)) {
        const float fbb = static_cast<float>(bb), fdb = static_cast<float>(db), fdd = static_cast<float>(dd);
        const float fdet = static_cast<float>(det);
        float M[3][2];
        for (int ch = 0; ch < 3; ++ch) {
          const float a0 = fbb * D[ch], a1 = fdb * B[ch];
          M[ch][0] = (a0 - a1) / fdet;
          const float b0 = fdd * B[ch], b1 = fdb * D[ch];
          M[ch][1] = (b0 - b1) / fdet;
        }
        const float floor_ab = static_cast<float>(1e-6);
        for (long i = 0; i < hw; ++i) {
          if (!support_[i]) continue;
          const float* px = &pixels_[3 * i];
          const float s0 = std::fma(px[2], M[2][0], std::fma(px[1], M[1][0], px[0] * M[0][0]));
          const float s1 = std::fma(px[2], M[2][1], std::fma(px[1], M[1][1], px[0] * M[0][1]));
          const float alpha = s0 / std::max(s0 + s1, floor_ab);
          weights_[i] = std::isnan(alpha) ? alpha : std::min(std::max(alpha, 0.0f), 1.0f);
        }
        coverage = true;
      }
    }
    if (!coverage)
      for (long i = 0; i < hw; ++i) weights_[i] = inside_[i] ? 1.0f : 0.0f;
    const double area = static_cast<double>(numpy_sum(weights_.data(), hw));
    if (!(area != 0.0)) return res;  // Python raises ZeroDivisionError: let it
    // weights.sum(axis=0): rows added in order (numpy's pairwise sum for a single column).
    cols_.assign(static_cast<size_t>(w), 0.0f);
    if (w == 1) {
      cols_[0] = numpy_sum(weights_.data(), h, 1);
    } else {
      for (long c = 0; c < w; ++c) cols_[c] = weights_[c];
      for (long r = 1; r < h; ++r)
        for (long c = 0; c < w; ++c) cols_[c] = cols_[c] + weights_[r * w + c];
    }
    rows_.resize(static_cast<size_t>(h));
    for (long r = 0; r < h; ++r) rows_[r] = numpy_sum(&weights_[r * w], w);
    ramp_.resize(static_cast<size_t>(std::max(h, w)));
    for (size_t i = 0; i < ramp_.size(); ++i) ramp_[i] = static_cast<float>(i);
    const double u = static_cast<double>(sdot(w, cols_.data(), ramp_.data())) / area;
    const double v = static_cast<double>(sdot(h, rows_.data(), ramp_.data())) / area;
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
  std::vector<float> P_;
  int n_;
  TrackerParams p_;
  // Scratch, reused between calls.
  std::vector<std::int8_t> labels_;
  std::vector<std::uint8_t> seen_, inside_, support_;
  std::vector<long> blob_, comp_, stack_;
  std::vector<int> dist_;
  std::vector<std::uint8_t> ring_[3];
  std::vector<float> pixels_, weights_, cols_, rows_, ramp_;
};

}  // namespace dots
}  // namespace drake_vs_kernels

#ifdef DRAKE_VS_DOTS_FMA_TARGET
#pragma GCC pop_options
#endif

namespace drake_vs_kernels {
namespace dots {

// Whether this CPU runs the tracker's code (FMA on x86-64; always elsewhere).
inline bool tracker_supported() {
#ifdef DRAKE_VS_DOTS_FMA_TARGET
  return __builtin_cpu_supports("fma");
#else
  return true;
#endif
}

}  // namespace dots
}  // namespace drake_vs_kernels
