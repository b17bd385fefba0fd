// The visual stop conditions of drake_vs.simulation.StopMonitor._judge as one pass over a
// sample: which condition (if any) ends the run.  The caller writes the message.
#pragma once

#include <cmath>

#include "dense.hpp"  // kInf

namespace drake_vs_kernels {

enum StopCode {
  kContinue = 0,
  kNonFinite = 1,     // diverged: a feature, depth or twist is NaN or inf
  kFeaturesLost = 2,  // a feature lost (stop_on_loss) or fewer than 3 left
  kRetreat = 3,       // diverged: a depth beyond max_depth
  kConverged = 4,     // ||s - s*|| (visible features) < tolerance
  kLocalMinimum = 5,  // |twist| < ratio * gain * ||e||
  kSingular = 6,      // condition >= singular_condition (or NaN)
  kPoseInvalid = 7,   // the pose estimate is invalid (pose_valid < 0.5)
};

struct StopCheckParameters {
  double tolerance;
  double max_depth;
  double local_minimum_factor2;  // (ratio * gain)^2
  bool check_local_minimum;      // IBVS: also drop a visible feature whose depth is not finite
  bool stop_on_loss;
  double singular_condition;
};

struct StopCheckResult {
  int code;
  double error2;     // ||e||^2 over the visible features
  double twist2;
  double depth_max;  // largest non-NaN depth (0 if none is finite)
  int deepest;       // index of depth_max
  int visible_count;
};

// law_error (law_error_size values, or null): a law with its own error (pbvs, hybrid,
// partitioned) converges on it, while it acts (a finite condition), instead of on ||s - s*||.
// pose_valid (or null): the pose estimate's flag.
inline StopCheckResult stop_check(int n, const double* s, const double* s_star, const double* Z,
                                  const double* visible_in, const double* twist, double condition,
                                  const StopCheckParameters& p, const double* law_error = nullptr,
                                  int law_error_size = 0, const double* pose_valid = nullptr) {
  StopCheckResult r{kContinue, 0.0, 0.0, 0.0, 0, 0};
  double error2_all = 0.0, error2_visible = 0.0, visible_sum = 0.0, visible_min = kInf;
  bool any_finite = false;
  double depth_max = -kInf;
  int deepest = 0;
  for (int i = 0; i < n; ++i) {
    const double ex = s[2 * i] - s_star[2 * i], ey = s[2 * i + 1] - s_star[2 * i + 1];
    error2_all += ex * ex;
    error2_all += ey * ey;
    if (std::isfinite(Z[i])) any_finite = true;
    if (!std::isnan(Z[i]) && Z[i] > depth_max) { depth_max = Z[i]; deepest = i; }
    double v = visible_in[i];
    if (p.check_local_minimum && !std::isfinite(Z[i])) v = 0.0;
    visible_sum += v;
    if (v < visible_min) visible_min = v;
    error2_visible += (v * ex) * (v * ex);
    error2_visible += (v * ey) * (v * ey);
  }
  if (!any_finite) depth_max = 0.0;
  for (int k = 0; k < 6; ++k) r.twist2 += twist[k] * twist[k];
  r.depth_max = depth_max;
  r.deepest = deepest;
  r.visible_count = static_cast<int>(visible_sum);
  r.error2 = error2_all;
  if (!std::isfinite(error2_all + r.twist2 + depth_max)) { r.code = kNonFinite; return r; }
  if (visible_min < 0.5) {
    if (p.stop_on_loss || r.visible_count < 3) { r.code = kFeaturesLost; return r; }
    r.error2 = error2_visible;
  }
  if (depth_max > p.max_depth) { r.code = kRetreat; return r; }
  if (pose_valid != nullptr && *pose_valid < 0.5) { r.code = kPoseInvalid; return r; }
  if (law_error != nullptr) {
    double law_error2 = 0.0;
    for (int k = 0; k < law_error_size; ++k) law_error2 += law_error[k] * law_error[k];
    if (!std::isfinite(law_error2)) { r.code = kNonFinite; return r; }
    if (std::isfinite(condition) && law_error2 < p.tolerance * p.tolerance) { r.code = kConverged; return r; }
  } else if (r.error2 < p.tolerance * p.tolerance) {
    r.code = kConverged;
    return r;
  }
  if (p.check_local_minimum && r.twist2 < p.local_minimum_factor2 * r.error2) { r.code = kLocalMinimum; return r; }
  if (!(condition < p.singular_condition)) { r.code = kSingular; return r; }
  return r;
}

}  // namespace drake_vs_kernels
