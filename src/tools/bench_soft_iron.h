// compass-bench: the soft-iron rows (`--scenario softiron`). Included by
// compass_bench.cc inside its anonymous namespace, after its helpers
// (Make, Scenario, RunSamples, WrapDeg, Concatenate, RandomOffset, Plot,
// SavePlot), which it uses as they are.
//
// Simulated soft iron: W_dev = I + (E + Eᵀ)/2 with every entry of E uniform
// in [−a, a] (the simulator's soft_iron matrix S: mag = S·B + c); the true
// correction is S⁻¹ (symmetric). For a = 0, 0.05, 0.15 and 20 seeds each:
// 3 figures of eight (paper_a), then the slow tilted 360° turn; heading RMS
// over the turn, per sample and through the daemon's heading filter, for the
// stage on (the defaults), the sphere alone ([calibration.soft_iron]
// enabled = false) and the true correction; plus when W was first adopted
// and ‖W/∛det W − I‖_F. Flat-only motion: 20 slow flat turns from a fresh
// start with a = 0.15 (the stage must not adopt). The plot: raw samples and
// corrected ones (stage on) of one a = 0.15 run, |·| against time, with the
// sphere's radius.
#ifndef COMPASSD_TOOLS_BENCH_SOFT_IRON_H_
#define COMPASSD_TOOLS_BENCH_SOFT_IRON_H_

#include "compassd/soft_iron_calibrator.h"

struct SoftIronRun {
  double heading_raw_rms_deg = NAN, heading_filtered_rms_deg = NAN;
  double peer_raw_rms_deg = NAN, peer_filtered_rms_deg = NAN;  // NXP-style buffered fit
  double truth_raw_rms_deg = NAN, truth_filtered_rms_deg = NAN;
  double first_adoption_s = NAN;
  double first_adoption_figures = NAN;
  double deviation = NAN;          // ‖W/∛det W − I‖_F at the end
  double error_to_truth_W = NAN;   // ‖W − W_true‖_F at the end
  double offset_error_uT = NAN;
};

Eigen::Matrix3d RandomSoftIron(double a, uint64_t seed) {
  std::mt19937_64 rng(seed * 7919 + 17);
  std::uniform_real_distribution<double> u(-a, a);
  Eigen::Matrix3d e;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) e(r, c) = u(rng);
  return Eigen::Matrix3d::Identity() + 0.5 * (e + e.transpose());
}

// The peer: an NXP-style 10-element ellipsoid fit (as in MotionCal), buffered
// over every sample it is given. The quadric xᵀAx + bᵀx + d = 0 with the
// 10 coefficients normalised to unit length is the eigenvector of the
// smallest eigenvalue of the 10×10 moment matrix of (x², y², z², 2xy, 2xz,
// 2yz, x, y, z, 1) (samples centred on their mean for the rounding); then
// c = −A⁻¹b/2 and W = A^½ scaled to det 1. Written independently of
// compassd's own fit (which normalises trace A = 3 instead) so the two can
// be compared.
struct PeerFit {
  bool ok = false;
  Eigen::Vector3d offset_uT = Eigen::Vector3d::Zero();
  Eigen::Matrix3d correction = Eigen::Matrix3d::Identity();
};
PeerFit NxpStyleEllipsoidFit(const std::vector<Eigen::Vector3d>& m) {
  PeerFit fit;
  if (m.size() < 10) return fit;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3d& x : m) mean += x;
  mean /= static_cast<double>(m.size());
  double scale = 0.0;
  for (const Eigen::Vector3d& x : m) scale += (x - mean).norm();
  scale /= static_cast<double>(m.size());
  Eigen::Matrix<double, 10, 10> q = Eigen::Matrix<double, 10, 10>::Zero();
  for (const Eigen::Vector3d& x : m) {
    const Eigen::Vector3d u = (x - mean) / scale;
    Eigen::Matrix<double, 10, 1> v;
    v << u.x() * u.x(), u.y() * u.y(), u.z() * u.z(), 2 * u.x() * u.y(), 2 * u.x() * u.z(),
        2 * u.y() * u.z(), u.x(), u.y(), u.z(), 1.0;
    q += v * v.transpose();
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 10, 10>> eig(q);
  Eigen::Matrix<double, 10, 1> th = eig.eigenvectors().col(0);
  Eigen::Matrix3d a;
  a << th(0), th(3), th(4), th(3), th(1), th(5), th(4), th(5), th(2);
  if (a.trace() < 0) a = -a, th = -th;
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> ae(a);
  if (!(ae.eigenvalues().minCoeff() > 0.0)) return fit;
  const Eigen::Vector3d centre_u = -0.5 * a.inverse() * th.segment<3>(6);
  const Eigen::Matrix3d root = ae.eigenvectors() * ae.eigenvalues().cwiseSqrt().asDiagonal() *
                               ae.eigenvectors().transpose();
  fit.correction = root / std::cbrt(root.determinant());
  fit.offset_uT = mean + scale * centre_u;
  fit.ok = fit.correction.allFinite() && fit.offset_uT.allFinite();
  return fit;
}

// The accelerometer gate of the dip diagnostic (m/s²): | |a| − g | at most
// this. The simulator's accelerometer noise is 0.02 m/s² per axis.
constexpr double kDipGateMps2 = 0.3;
// The dip spread's clip, in robust standard deviations (see DipConsistency).
constexpr double kDipClipMads = 0.0;

// COMPASS_BENCH_SOFT_IRON_DEBUG only: the DIP CONSISTENCY of a calibration
// (c, W) over the samples a stage has seen. While the device turns in a
// fixed field, the corrected field's component along gravity,
// z = ĝᵀ W (m − c), is |B| sin(dip) at every orientation; a wrong (c, W)
// makes it vary with the orientation. ĝ is the accelerometer's direction,
// used only where | |a| − g | ≤ gate_mps2 (g: the median |a| of the run):
// linear acceleration tilts it (by |a_lin⊥|/g rad, which the gate does not
// see) and noise adds to it. Each sample is weighted by 1/(samples in its
// direction bin), the bin of the stage's own corrected direction when the
// candidate is scored (`bin_w`, `bin_c`), so one pose held for a while counts
// once, as in the stage's bins. Reported: the weighted standard deviation of
// z (µT) and of the dip angle asin(z/|W (m − c)|) (degrees). With an exact
// (c, W), sd(z) is the magnetometer noise along ĝ (σ) combined with
// |B_h|·(ĝ's direction error). Exploration switches (debug only; the
// tables never use them): COMPASS_BENCH_DIP_GATE=<m/s²> replaces
// kDipGateMps2; COMPASS_BENCH_DIP_ROT=<deg/s> also drops samples whose field
// direction (about the offset in use) turns faster than that over ±0.1 s;
// COMPASS_BENCH_DIP_IDEAL_GATE=<m/s²> keeps only samples whose TRUE linear
// acceleration is at most that (an oracle, simulator only);
// COMPASS_BENCH_DIP_GATE_TRUTH=1 scores the truth's ĝ on the same samples as
// the accelerometer's; COMPASS_BENCH_DIP_CLIP=<k> leaves out z beyond k
// robust standard deviations. test/bench/README.md has what they gave.
struct DipSample {
  Eigen::Vector3d mag_uT;
  Eigen::Vector3d up;  // unit vector along gravity (device frame), the sensor's or the truth's
  bool gated = false;  // | |a| − g | ≤ the gate
};
struct DipSpread {
  double sd_uT = NAN;
  double sd_deg = NAN;
  int n = 0;
};
DipSpread DipConsistency(const std::vector<DipSample>& s, size_t end, const Eigen::Vector3d& c,
                         const Eigen::Matrix3d& w, const Eigen::Vector3d& bin_c,
                         const Eigen::Matrix3d& bin_w) {
  std::vector<double> bin_count(SoftIronEstimator::kBinCount, 0.0);
  std::vector<int> bin(end, -1);
  for (size_t i = 0; i < end && i < s.size(); ++i) {
    if (!s[i].gated) continue;
    const Eigen::Vector3d d = bin_w * (s[i].mag_uT - bin_c);
    if (!(d.norm() > 0.0)) continue;
    bin[i] = SoftIronEstimator::BinOf(d);
    bin_count[static_cast<size_t>(bin[i])] += 1.0;
  }
  // Robust to the accelerometer's rare large errors (linear acceleration
  // across g: up to 20° on the simulator's figures of eight, which the |a|
  // gate does not see): samples whose z lies more than kDipClipMads robust
  // standard deviations (1.4826 × the median absolute deviation) from the
  // median are left out; kDipClipMads ≤ 0 keeps every sample.
  std::vector<double> zs;
  for (size_t i = 0; i < end && i < s.size(); ++i)
    if (bin[i] >= 0) zs.push_back(s[i].up.dot(w * (s[i].mag_uT - c)));
  double z_median = 0.0, z_clip = INFINITY;
  const char* clip_env = std::getenv("COMPASS_BENCH_DIP_CLIP");
  const double clip_mads = clip_env != nullptr ? std::atof(clip_env) : kDipClipMads;
  if (!zs.empty() && clip_mads > 0.0) {
    std::vector<double> v = zs;
    std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
    z_median = v[v.size() / 2];
    for (double& x : v) x = std::abs(x - z_median);
    std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
    z_clip = clip_mads * 1.4826 * v[v.size() / 2];
  }
  double sw = 0, sz = 0, szz = 0, sd = 0, sdd = 0;
  DipSpread r;
  for (size_t i = 0; i < end && i < s.size(); ++i) {
    if (bin[i] < 0) continue;
    const double wt = 1.0 / bin_count[static_cast<size_t>(bin[i])];
    const Eigen::Vector3d b = w * (s[i].mag_uT - c);
    const double z = s[i].up.dot(b);
    if (std::abs(z - z_median) > z_clip) continue;
    const double dip = std::asin(std::clamp(z / b.norm(), -1.0, 1.0)) * 180.0 / M_PI;
    sw += wt, sz += wt * z, szz += wt * z * z, sd += wt * dip, sdd += wt * dip * dip, ++r.n;
  }
  if (sw > 0.0) {
    const double mz = sz / sw, md = sd / sw;
    r.sd_uT = std::sqrt(std::max(0.0, szz / sw - mz * mz));
    r.sd_deg = std::sqrt(std::max(0.0, sdd / sw - md * md));
  }
  return r;
}
// The gate (| |a| − g | ≤ gate_mps2, g the median |a|) applied to a run's samples.
void GateDipSamples(std::vector<DipSample>* s, const std::vector<double>& accel_norm,
                    double gate_mps2) {
  std::vector<double> sorted = accel_norm;
  if (sorted.empty()) return;
  std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
  const double g = sorted[sorted.size() / 2];
  for (size_t i = 0; i < s->size(); ++i) (*s)[i].gated = std::abs(accel_norm[i] - g) <= gate_mps2;
}

// Over the fits of a set of runs (debug only): the fits where the fit's and
// the held (c, W)'s heading on the scored turn ("if held", "held if kept")
// differ by more than kDipDecisiveDeg, and in how many of them the lower dip
// spread belongs to the lower heading error, with the accelerometer's ĝ and
// with the truth's.
constexpr double kDipDecisiveDeg = 0.3;
struct DipTally {
  int decisive = 0;
  int right_accel = 0;
  int right_truth = 0;
  std::vector<double> g_error_deg;  // angle between the accelerometer's ĝ and the truth's, gated samples
};

const SoftIronCalibrator* AsSoftIron(const Calibrator& cal) {
  return dynamic_cast<const SoftIronCalibrator*>(&cal);
}

SoftIronRun RunSoftIronSeed(const BenchOptions& options, bool stage_on, double a, uint64_t seed,
                            std::vector<cv::Point2d>* raw_norm = nullptr,
                            std::vector<cv::Point2d>* cal_norm = nullptr,
                            DipTally* dip_tally = nullptr) {
  std::mt19937_64 offset_rng(900 + seed);
  const Eigen::Vector3d offset = RandomOffset(&offset_rng);
  const Eigen::Matrix3d s = RandomSoftIron(a, seed);
  const Eigen::Matrix3d w_true = s.inverse();
  SimScenarioOptions fig = Scenario(SimScenario::kPaperA, 3, 900 + seed, offset);
  fig.coil_rest_s = 0.0;
  fig.device.soft_iron = s;
  SimScenarioOptions turn = Scenario(SimScenario::kTiltedTurn, 1, 900 + seed, offset);
  turn.device.soft_iron = s;
  // The turn: 20–25° of tilt (pitch 20°, roll 10°: 22.3°).
  turn.tilt_pitch_deg = 20.0;
  turn.tilt_roll_deg = 10.0;
  ScenarioSimulator sim_fig(fig), sim_turn(turn);
  // The figures only: the carry into the (empty) coil is cut off.
  std::vector<SimSample> first = sim_fig.GenerateAll();
  for (const SimPhase& phase : sim_fig.phases())
    if (phase.label.rfind("carry", 0) == 0)
      first.erase(std::remove_if(first.begin(), first.end(),
                                 [&](const SimSample& x) { return x.time_s >= phase.start_s; }),
                  first.end());
  const std::vector<SimSample> samples = Concatenate(first, sim_turn.GenerateAll());
  const double figures_start = first.front().time_s + 1.0;  // after the start rest
  const double turn_start = first.back().time_s + 2.0 + 1.0;  // after the tilt-up
  std::vector<Eigen::Vector3d> figure_samples;
  for (const SimSample& x : first)
    if (x.time_s >= figures_start) figure_samples.push_back(x.imu.mag_device_uT);
  const PeerFit peer = NxpStyleEllipsoidFit(figure_samples);
  HeadingFilter peer_filter(options.heading_filter);
  double sum_peer = 0, sum_peer_raw = 0;
  BenchOptions o = options;
  o.calibrator.soft_iron.enabled = stage_on;
  auto cal = Make(o, CalibratorMode::kRls);
  HeadingFilter est_filter(options.heading_filter), tru_filter(options.heading_filter);
  VerticalFieldMonitor monitor(options.vertical_check);  // the daemon's pipeline
  double sum = 0, sum_truth = 0, sum_raw = 0, sum_truth_raw = 0;
  int n = 0;
  // COMPASS_BENCH_SOFT_IRON_DEBUG: every fit the stage applied, and when.
  const bool debug = std::getenv("COMPASS_BENCH_SOFT_IRON_DEBUG") != nullptr;
  std::vector<std::pair<double, EllipsoidFitResult>> fits;
  // The dip consistency of each fit (debug only): the samples so far, with
  // the accelerometer's ĝ and the truth's, and the (c, W) in use before it.
  struct FitContext {
    size_t samples_seen;
    Eigen::Vector3d held_c;
    Eigen::Matrix3d held_w;
  };
  std::vector<FitContext> fit_context;
  std::vector<DipSample> dip_accel, dip_truth;
  std::vector<double> accel_norm;
  std::vector<Eigen::Vector3d> sample_offset;
  for (const SimSample& x : samples) {
    const CalibrationEstimate before = debug ? cal->estimate() : CalibrationEstimate{};
    AddMonitored(cal.get(), &monitor, x.time_s, x.imu.mag_device_uT, x.imu.accel_device_mps2);
    if (debug) {
      dip_accel.push_back({x.imu.mag_device_uT, x.imu.accel_device_mps2.normalized(), false});
      dip_truth.push_back(
          {x.imu.mag_device_uT, x.truth.q_world_device.conjugate() * Eigen::Vector3d::UnitZ(), true});
      accel_norm.push_back(x.imu.accel_device_mps2.norm());
      sample_offset.push_back(before.offset_uT);
    }
    if (const SoftIronCalibrator* si = debug ? AsSoftIron(*cal) : nullptr;
        si != nullptr && si->soft_iron_fits() != fits.size()) {
      fits.emplace_back(x.time_s, si->last_fit());
      fit_context.push_back({dip_accel.size(), before.offset_uT, before.soft_iron_correction});
    }
    const Eigen::Vector3d est_mag = cal->estimate().Correct(x.imu.mag_device_uT);
    const Eigen::Vector3d tru_mag = w_true * (x.imu.mag_device_uT - x.truth.offset_uT);
    if (raw_norm != nullptr && cal_norm != nullptr) {
      raw_norm->emplace_back(x.time_s, (x.imu.mag_device_uT - x.truth.offset_uT).norm());
      cal_norm->emplace_back(x.time_s, est_mag.norm());
    }
    const HeadingSolution est = SolveHeading(est_mag, x.imu.accel_device_mps2, options.heading);
    const HeadingSolution tru = SolveHeading(tru_mag, x.imu.accel_device_mps2, options.heading);
    const FilteredHeading est_f = est_filter.Update(x.time_s, est, est_mag, x.imu.accel_device_mps2);
    const FilteredHeading tru_f = tru_filter.Update(x.time_s, tru, tru_mag, x.imu.accel_device_mps2);
    const Eigen::Vector3d peer_mag = peer.correction * (x.imu.mag_device_uT - peer.offset_uT);
    const HeadingSolution pee = SolveHeading(peer_mag, x.imu.accel_device_mps2, options.heading);
    const FilteredHeading pee_f =
        peer_filter.Update(x.time_s, pee, peer_mag, x.imu.accel_device_mps2);
    if (x.time_s < turn_start || !est.valid() || !tru.valid()) continue;
    const double e = WrapDeg(est_f.magnetic_heading_deg - x.truth.heading_deg);
    const double et = WrapDeg(tru_f.magnetic_heading_deg - x.truth.heading_deg);
    const double er = WrapDeg(est.magnetic_heading_deg - x.truth.heading_deg);
    const double etr = WrapDeg(tru.magnetic_heading_deg - x.truth.heading_deg);
    sum += e * e, sum_truth += et * et, sum_raw += er * er, sum_truth_raw += etr * etr, ++n;
    const double ep = WrapDeg(pee_f.magnetic_heading_deg - x.truth.heading_deg);
    const double epr = pee.valid() ? WrapDeg(pee.magnetic_heading_deg - x.truth.heading_deg) : 180.0;
    sum_peer += ep * ep, sum_peer_raw += epr * epr;
  }
  SoftIronRun run;
  if (n > 0) {
    run.heading_filtered_rms_deg = std::sqrt(sum / n);
    run.truth_filtered_rms_deg = std::sqrt(sum_truth / n);
    run.heading_raw_rms_deg = std::sqrt(sum_raw / n);
    run.truth_raw_rms_deg = std::sqrt(sum_truth_raw / n);
    if (peer.ok) {
      run.peer_filtered_rms_deg = std::sqrt(sum_peer / n);
      run.peer_raw_rms_deg = std::sqrt(sum_peer_raw / n);
    }
  }
  const Eigen::Matrix3d w = cal->estimate().soft_iron_correction;
  run.deviation = SoftIronDeviation(w);
  run.error_to_truth_W = (w - w_true / std::cbrt(w_true.determinant())).norm();
  run.offset_error_uT = (cal->estimate().offset_uT - offset).norm();
  if (const SoftIronCalibrator* si = AsSoftIron(*cal)) {
    run.first_adoption_s = si->first_adoption_s() - figures_start;
    run.first_adoption_figures = run.first_adoption_s / fig.motion_period_s;
    if (std::getenv("COMPASS_BENCH_SOFT_IRON_DEBUG") != nullptr) {
      const EllipsoidFitResult& f = si->last_fit();
      std::printf("    a %.2f seed %2d: on %.3f peer %.3f true %.3f deg; adopt %.1f s; fits %lu "
                  "adopt %lu fallback %lu relearn %lu; last fit n %d cov %.2f sigma %.4f F %.1f "
                  "cond %.3f '%s'; |W-Wt| %.4f offset err %.3f uT\n",
                  a, static_cast<int>(seed), run.heading_raw_rms_deg, run.peer_raw_rms_deg,
                  run.truth_raw_rms_deg, run.first_adoption_s,
                  static_cast<unsigned long>(si->soft_iron_fits()),
                  static_cast<unsigned long>(si->soft_iron_adoptions()),
                  static_cast<unsigned long>(si->soft_iron_fallbacks()),
                  static_cast<unsigned long>(si->relearn_count()), f.samples, f.coverage,
                  f.shape_sigma, f.f_ratio, f.condition, f.why_not, run.error_to_truth_W,
                  run.offset_error_uT);
      // Each fit "if held": the per-sample heading RMS over the scored turn
      // had the fit's (c, W) been adopted when it was applied and kept
      // (whether or not the stage adopted it), with its errors.
      const Eigen::Matrix3d w_unit = w_true / std::cbrt(w_true.determinant());
      const char* gate_env = std::getenv("COMPASS_BENCH_DIP_GATE");
      GateDipSamples(&dip_accel, accel_norm, gate_env ? std::atof(gate_env) : kDipGateMps2);
      if (const char* e = std::getenv("COMPASS_BENCH_DIP_ROT"); e != nullptr)
        for (size_t i = 0; i < dip_accel.size(); ++i) {
          const size_t j = i >= 10 ? i - 10 : 0, k = std::min(i + 10, dip_accel.size() - 1);
          const Eigen::Vector3d c_i = sample_offset[i];
          const Eigen::Vector3d u0 = (samples[j].imu.mag_device_uT - c_i).normalized();
          const Eigen::Vector3d u1 = (samples[k].imu.mag_device_uT - c_i).normalized();
          const double rate = std::acos(std::clamp(u0.dot(u1), -1.0, 1.0)) * 180.0 / M_PI /
                              std::max(1e-3, samples[k].time_s - samples[j].time_s);
          dip_accel[i].gated = dip_accel[i].gated && rate <= std::atof(e);
        }
      if (std::getenv("COMPASS_BENCH_DIP_IDEAL_GATE") != nullptr)
        for (size_t i = 0; i < dip_accel.size(); ++i)
          dip_accel[i].gated = samples[i].truth.linear_accel_world_mps2.norm() <=
                               std::atof(std::getenv("COMPASS_BENCH_DIP_IDEAL_GATE"));
      std::vector<double> g_error_deg;
      for (size_t i = 0; i < dip_accel.size(); ++i)
        if (dip_accel[i].gated)
          g_error_deg.push_back(std::acos(std::clamp(dip_accel[i].up.dot(dip_truth[i].up), -1.0, 1.0)) *
                                180.0 / M_PI);
      if (dip_tally != nullptr)
        dip_tally->g_error_deg.insert(dip_tally->g_error_deg.end(), g_error_deg.begin(),
                                      g_error_deg.end());
      std::sort(g_error_deg.begin(), g_error_deg.end());
      if (!g_error_deg.empty())
        std::printf("      dip: %zu of %zu samples gated; the accelerometer's g is off the truth's "
                    "by median %.2f, 90th / 99th percentile %.2f / %.2f, max %.2f deg there\n",
                    g_error_deg.size(), dip_accel.size(), g_error_deg[g_error_deg.size() / 2],
                    g_error_deg[g_error_deg.size() * 9 / 10],
                    g_error_deg[g_error_deg.size() * 99 / 100], g_error_deg.back());
      if (std::getenv("COMPASS_BENCH_DIP_GATE_TRUTH") != nullptr)
        for (size_t i = 0; i < dip_truth.size(); ++i) dip_truth[i].gated = dip_accel[i].gated;
      for (size_t k = 0; k < fits.size(); ++k) {
        const double t = fits[k].first;
        const EllipsoidFitResult& g = fits[k].second;
        const FitContext& ctx = fit_context[k];
        const auto dip = [&](const std::vector<DipSample>& d, const Eigen::Vector3d& c,
                             const Eigen::Matrix3d& wc) {
          return DipConsistency(d, ctx.samples_seen, c, wc, ctx.held_c, ctx.held_w);
        };
        const DipSpread af = dip(dip_accel, g.offset_uT, g.correction);
        const DipSpread ah = dip(dip_accel, ctx.held_c, ctx.held_w);
        const DipSpread at = dip(dip_accel, offset, w_unit);
        const DipSpread tf = dip(dip_truth, g.offset_uT, g.correction);
        const DipSpread th = dip(dip_truth, ctx.held_c, ctx.held_w);
        const DipSpread tt = dip(dip_truth, offset, w_unit);
        // The scored turn's per-sample heading RMS with (c, W) held fixed.
        const auto turn_rms_deg = [&](const Eigen::Vector3d& c, const Eigen::Matrix3d& wc) {
          double sum_deg2 = 0;
          int scored = 0;
          for (const SimSample& x : samples) {
            if (x.time_s < turn_start) continue;
            const HeadingSolution h = SolveHeading(wc * (x.imu.mag_device_uT - c),
                                                   x.imu.accel_device_mps2, options.heading);
            if (!h.valid()) continue;
            const double e = WrapDeg(h.magnetic_heading_deg - x.truth.heading_deg);
            sum_deg2 += e * e, ++scored;
          }
          return scored > 0 ? std::sqrt(sum_deg2 / scored) : NAN;
        };
        const double fit_deg = turn_rms_deg(g.offset_uT, g.correction);
        const double kept_deg = turn_rms_deg(ctx.held_c, ctx.held_w);
        std::printf("      t %5.1f fit if held %.3f deg; cov %.2f sigma %.4f sc %.2f F %.1f "
                    "|W-Wt| %.4f |c-c| %.2f uT '%s'\n",
                    t, fit_deg, g.coverage,
                    g.shape_sigma, g.offset_sigma_uT, g.f_ratio, (g.correction - w_unit).norm(),
                    (g.offset_uT - offset).norm(), g.why_not);
        std::printf("        dip sd (uT) fit / held / truth: accel g %.3f / %.3f / %.3f "
                    "(%.2f / %.2f / %.2f deg, n %d of %zu), true g %.3f / %.3f / %.3f; "
                    "held if kept %.3f deg\n",
                    af.sd_uT, ah.sd_uT, at.sd_uT, af.sd_deg, ah.sd_deg, at.sd_deg, af.n,
                    ctx.samples_seen, tf.sd_uT, th.sd_uT, tt.sd_uT, kept_deg);
        if (dip_tally != nullptr && std::abs(fit_deg - kept_deg) > kDipDecisiveDeg) {
          ++dip_tally->decisive;
          if ((fit_deg < kept_deg) == (af.sd_uT < ah.sd_uT)) ++dip_tally->right_accel;
          if ((fit_deg < kept_deg) == (tf.sd_uT < th.sd_uT)) ++dip_tally->right_truth;
        }
      }
    }
  }
  return run;
}

double MedianOf(std::vector<double> v) {
  v.erase(std::remove_if(v.begin(), v.end(), [](double x) { return std::isnan(x); }), v.end());
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  const size_t h = v.size() / 2;
  return v.size() % 2 ? v[h] : 0.5 * (v[h - 1] + v[h]);
}
double MaxOf(const std::vector<double>& v) {
  double m = NAN;
  for (double x : v)
    if (!std::isnan(x)) m = std::isnan(m) ? x : std::max(m, x);
  return m;
}
// RMS of the headings `d` (degrees) about the circular mean of `ref`: the
// method's own mean (ref = d), or another's north; NaN when d is empty.
double RmsAboutMeanDeg(const std::vector<double>& d, const std::vector<double>& ref) {
  if (d.empty()) return NAN;
  const double mean = CircularMeanDeg(ref);
  double sum = 0;
  for (double v : d) sum += WrapDeg(v - mean) * WrapDeg(v - mean);
  return std::sqrt(sum / d.size());
}

void RunSoftIronSim(const BenchOptions& options) {
  const int seeds = options.quick ? 5 : 20;
  std::printf("\n== Soft iron (simulated): S = I + (E + E^T)/2, E uniform in [-a, a]; "
              "3 figures of eight, then a slow tilted 360 deg turn; %d seeds ==\n", seeds);
  for (double a : {0.0, 0.05, 0.15}) {
    std::vector<double> peer_raw, peer_filt;
    std::vector<double> on_raw, on_filt, off_raw, off_filt, tr_raw, tr_filt, adopt_s, adopt_fig,
        dev, werr, off_err, on_off_err;
    int adopted = 0;
    DipTally dip;
    for (int seed = 0; seed < seeds; ++seed) {
      const SoftIronRun on =
          RunSoftIronSeed(options, true, a, static_cast<uint64_t>(seed), nullptr, nullptr, &dip);
      const SoftIronRun off = RunSoftIronSeed(options, false, a, static_cast<uint64_t>(seed));
      on_raw.push_back(on.heading_raw_rms_deg), on_filt.push_back(on.heading_filtered_rms_deg);
      off_raw.push_back(off.heading_raw_rms_deg), off_filt.push_back(off.heading_filtered_rms_deg);
      peer_raw.push_back(on.peer_raw_rms_deg), peer_filt.push_back(on.peer_filtered_rms_deg);
      tr_raw.push_back(on.truth_raw_rms_deg), tr_filt.push_back(on.truth_filtered_rms_deg);
      adopt_s.push_back(on.first_adoption_s), adopt_fig.push_back(on.first_adoption_figures);
      if (!std::isnan(on.first_adoption_s)) ++adopted;
      dev.push_back(on.deviation), werr.push_back(on.error_to_truth_W);
      on_off_err.push_back(on.offset_error_uT), off_err.push_back(off.offset_error_uT);
    }
    std::printf("  a = %.2f: per-sample heading RMS median %.3f worst %.3f deg (sphere only: "
                "%.3f / %.3f; true correction: %.3f / %.3f); filtered median %.3f worst %.3f deg "
                "(sphere only %.3f / %.3f; true %.3f / %.3f)\n",
                a, MedianOf(on_raw), MaxOf(on_raw), MedianOf(off_raw), MaxOf(off_raw),
                MedianOf(tr_raw), MaxOf(tr_raw), MedianOf(on_filt), MaxOf(on_filt),
                MedianOf(off_filt), MaxOf(off_filt), MedianOf(tr_filt), MaxOf(tr_filt));
    std::printf("           peer (NXP-style ellipsoid fit buffered over the figures' samples): "
                "per-sample median %.3f worst %.3f deg, filtered median %.3f worst %.3f deg\n",
                MedianOf(peer_raw), MaxOf(peer_raw), MedianOf(peer_filt), MaxOf(peer_filt));
    std::printf("           adopted in %d/%d; first adoption after median %.1f s (%.2f figures) "
                "worst %.1f s (%.2f figures) of motion; |W/cbrt(det W) - I|_F median %.4f max "
                "%.4f; |W - W_true|_F median %.4f max %.4f; offset error median %.3f max %.3f uT "
                "(sphere only %.3f / %.3f)\n",
                adopted, seeds, MedianOf(adopt_s), MedianOf(adopt_fig), MaxOf(adopt_s),
                MaxOf(adopt_fig), MedianOf(dev), MaxOf(dev), MedianOf(werr), MaxOf(werr),
                MedianOf(on_off_err), MaxOf(on_off_err), MedianOf(off_err), MaxOf(off_err));
    if (std::getenv("COMPASS_BENCH_SOFT_IRON_DEBUG") != nullptr && dip.decisive > 0)
      std::printf("           dip: of the fits whose heading if held differs from the held "
                  "(c, W)'s by > %.1f deg (%d), the lower dip spread picks the better one in %d "
                  "with the accelerometer's g, %d with the truth's; the accelerometer's g on the "
                  "gated samples is off by median %.2f, 90th percentile %.2f deg\n",
                  kDipDecisiveDeg, dip.decisive, dip.right_accel, dip.right_truth,
                  MedianOf(dip.g_error_deg),
                  [&] {
                    std::vector<double> v = dip.g_error_deg;
                    std::sort(v.begin(), v.end());
                    return v.empty() ? NAN : v[v.size() * 9 / 10];
                  }());
  }
  {  // Flat-only motion from a fresh start: not observable, must not adopt.
    int adopted = 0;
    std::vector<double> dev;
    for (int seed = 0; seed < seeds; ++seed) {
      std::mt19937_64 offset_rng(950 + seed);
      SimScenarioOptions flat = Scenario(SimScenario::kFlatTurns, 20, 950 + seed,
                                         RandomOffset(&offset_rng));
      flat.device.soft_iron = RandomSoftIron(0.15, static_cast<uint64_t>(seed));
      ScenarioSimulator sim(flat);
      auto cal = Make(options, CalibratorMode::kRls);
      RunSamples(cal.get(), sim.GenerateAll(), [](const SimSample&, const SampleVerdict&) {});
      if (cal->estimate().soft_iron_adopted) ++adopted;
      dev.push_back(SoftIronDeviation(cal->estimate().soft_iron_correction));
    }
    std::printf("  flat-only motion (20 slow flat turns, a = 0.15, fresh start): adopted in "
                "%d/%d; |W/cbrt(det W) - I|_F max %.4f\n", adopted, seeds, MaxOf(dev));
  }
  {  // Plot: |raw − c_true| and |corrected| of one a = 0.15 run.
    std::vector<cv::Point2d> raw, corrected;
    RunSoftIronSeed(options, true, 0.15, 3, &raw, &corrected);
    Plot plot;
    plot.title = "Soft iron a = 0.15 (seed 3): raw |m - c| and corrected |W (m - c)|";
    plot.x_label = "time [s]";
    plot.y_label = "field magnitude [uT]";
    Series s_raw{"raw |m - c_true|", kBufferedColor, raw, false};
    Series s_cal{"corrected (stage on)", kRlsColor, corrected, false};
    std::vector<cv::Point2d> sphere;
    if (!raw.empty()) {
      sphere.emplace_back(raw.front().x, 48.0);
      sphere.emplace_back(raw.back().x, 48.0);
    }
    Series s_sphere{"sphere R = 48 uT", kTruthColor, sphere, false};
    plot.series = {s_raw, s_cal, s_sphere};
    SavePlot(plot, options, "soft_iron_magnitude.png");
  }
}

// `--scenario broad-softiron`: real motion with a known soft iron. Each
// undisturbed BROAD trial's magnetometer columns are distorted about the
// recording's own centre c (the truth column): m' = c + S (m − c), with S
// symmetric of condition number 1.15 or 1.30 (eigenvalues 1/√κ … √κ scaled
// to det 1, two fixed axis rotations). The true correction W = S⁻¹ maps m'
// back onto the recording, so the known-correction floor is the truth
// sphere's heading of the unmodified trial. Reported per trial and S: when
// the offset comes within 0.5 µT of c for good (seconds after the first
// motion), the share of samples the calibrator calls disturbed, the
// per-sample heading RMS on the BROAD table's scored rows for the stage, the
// sphere alone and the floor, ‖W − W_true‖_F at the end. Then the unmodified
// trials with the stage on: per-sample heading against the whole-trial
// ellipsoid fit (the BROAD table's reference) and the truth sphere, and
// ‖W/∛det W − I‖_F, each followed by a "why:" line (PrintBroadSoftIronWhy:
// what those figures measure).
Eigen::Matrix3d InjectedSoftIron(double condition, int which) {
  const double r = std::sqrt(condition);
  const Eigen::Vector3d axes = Eigen::Vector3d(1.0 / r, 1.0, r) / std::cbrt(1.0);
  const Eigen::Matrix3d rot =
      which == 0 ? Eigen::AngleAxisd(0.6, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix()
                 : Eigen::AngleAxisd(2.1, Eigen::Vector3d(-2, 1, 1).normalized()).toRotationMatrix();
  return rot * axes.asDiagonal() * rot.transpose();
}

struct BroadSoftIronRun {
  double settle_s = NAN;          // offset within 0.5 µT for good, from the first motion
  double disturbed_share = NAN;   // samples in state "disturbed" / all samples
  double head_raw_deg = NAN, floor_raw_deg = NAN;
  double w_error = NAN, deviation = NAN;
  double final_offset_error_uT = NAN;
  // The same against the centre of an ellipsoid fitted over the distorted
  // trial's moving rows: the recording's own soft iron puts it off the truth
  // column (a sphere centre), and an ellipsoid fit converges to it.
  double settle_ellipsoid_s = NAN;
  double ellipsoid_to_truth_uT = NAN;
  int scored = 0;
};

BroadSoftIronRun RunBroadSoftIronTrial(const BenchOptions& options, const ReplayRecording& rec,
                                       const Eigen::Matrix3d& s, bool stage_on) {
  BroadSoftIronRun run;
  BenchOptions o = options;
  o.calibrator.soft_iron.enabled = stage_on;
  auto cal = Make(o, CalibratorMode::kRls);
  VerticalFieldMonitor monitor(options.vertical_check);
  double first_motion = NAN, last_bad = NAN, last_bad_ellipsoid = NAN;
  long disturbed = 0;
  std::vector<ReplayRow> distorted = rec.rows;
  for (ReplayRow& row : distorted)
    row.sample.mag_device_uT =
        row.truth.offset_uT + s * (row.sample.mag_device_uT - row.truth.offset_uT);
  const auto moving = [&](size_t i) { return distorted[i].truth.still == 0.0; };
  const EllipsoidFit ellipsoid = FitEllipsoid(distorted, FitSphere(distorted, moving), moving);
  run.ellipsoid_to_truth_uT = (ellipsoid.center_uT - rec.rows.back().truth.offset_uT).norm();
  std::vector<double> est_diff, floor_diff;
  const Eigen::Matrix3d w_true = s.inverse();
  // COMPASS_BENCH_SOFT_IRON_DEBUG: every fit, every adoption, every
  // disturbed episode and every crossing of the 0.5 uT band.
  const bool debug = std::getenv("COMPASS_BENCH_SOFT_IRON_DEBUG") != nullptr && stage_on;
  uint64_t seen_fits = 0, seen_relearns = 0;
  bool was_disturbed = false, was_bad = true;
  double episode_start = 0.0, episode_max_residual = 0.0;
  // The dip consistency of each fit over the rows so far (DipConsistency):
  // the fit, the (c, W) in use before it and the truth (c, S⁻¹).
  std::vector<DipSample> dip;
  std::vector<double> dip_near, dip_far;  // dip sd fit / truth, fits < 2 µT and ≥ 2 µT off
  int dip_decisive = 0, dip_right = 0;
  if (debug) {
    std::vector<double> accel_norm;
    for (const ReplayRow& row : distorted) {
      dip.push_back({row.sample.mag_device_uT, row.sample.accel_device_mps2.normalized(), false});
      accel_norm.push_back(row.sample.accel_device_mps2.norm());
    }
    GateDipSamples(&dip, accel_norm, kDipGateMps2);
  }
  for (const ReplayRow& row : rec.rows) {
    const Eigen::Vector3d& c = row.truth.offset_uT;
    const Eigen::Vector3d m = c + s * (row.sample.mag_device_uT - c);
    const CalibrationEstimate before = debug ? cal->estimate() : CalibrationEstimate{};
    const SampleVerdict verdict =
        AddMonitored(cal.get(), &monitor, row.time_s, m, row.sample.accel_device_mps2);
    if (std::isnan(first_motion) && row.truth.still == 0.0) first_motion = row.time_s;
    const bool is_disturbed = cal->estimate().state == CalibrationState::kDisturbed;
    if (is_disturbed) ++disturbed;
    const double e = (cal->estimate().offset_uT - c).norm();
    if (e > 0.5) last_bad = row.time_s;
    if (!((cal->estimate().offset_uT - ellipsoid.center_uT).norm() <= 0.5))
      last_bad_ellipsoid = row.time_s;
    if (const SoftIronCalibrator* d = debug ? AsSoftIron(*cal) : nullptr) {
      if (d->soft_iron_fits() != seen_fits) {
        seen_fits = d->soft_iron_fits();
        const EllipsoidFitResult& f = d->last_fit();
        std::printf("      t %6.1f fit: n %4d cov %.2f sigma %.4f sc %.2f F %6.0f cond %.3f rms %.2f/%.2f "
                    "'%s' |c_fit-c| %.2f |c-c| %.2f |W-Wt| %.4f adopt %lu state %s\n",
                    row.time_s, f.samples, f.coverage, f.shape_sigma, f.offset_sigma_uT, f.f_ratio, f.condition,
                    f.rms_ellipsoid_uT, f.rms_sphere_uT, f.why_not, (f.offset_uT - c).norm(), e,
                    (d->correction() - w_true / std::cbrt(w_true.determinant())).norm(),
                    static_cast<unsigned long>(d->soft_iron_adoptions()),
                    std::string(ToString(cal->estimate().state)).c_str());
        const size_t seen = static_cast<size_t>(&row - rec.rows.data()) + 1;
        const Eigen::Matrix3d w_unit = w_true / std::cbrt(w_true.determinant());
        const DipSpread df =
            DipConsistency(dip, seen, f.offset_uT, f.correction, before.offset_uT,
                           before.soft_iron_correction);
        const DipSpread dh = DipConsistency(dip, seen, before.offset_uT, before.soft_iron_correction,
                                            before.offset_uT, before.soft_iron_correction);
        const DipSpread dt = DipConsistency(dip, seen, c, w_unit, before.offset_uT,
                                            before.soft_iron_correction);
        const double fit_off = (f.offset_uT - c).norm(), held_off = (before.offset_uT - c).norm();
        if (fit_off < 100.0) {
          (fit_off < 2.0 ? dip_near : dip_far).push_back(df.sd_uT / dt.sd_uT);
          if (std::abs(fit_off - held_off) > 0.5) {
            ++dip_decisive;
            if ((fit_off < held_off) == (df.sd_uT < dh.sd_uT)) ++dip_right;
          }
        }
        std::printf("        dip sd (uT) fit / held / truth %.3f / %.3f / %.3f (%.2f / %.2f / "
                    "%.2f deg, n %d of %zu); |c_held-c| %.2f |W_held-Wt| %.4f |W_fit-Wt| %.4f\n",
                    df.sd_uT, dh.sd_uT, dt.sd_uT, df.sd_deg, dh.sd_deg, dt.sd_deg, df.n, seen,
                    (before.offset_uT - c).norm(), (before.soft_iron_correction - w_unit).norm(),
                    (f.correction - w_unit).norm());
      }
      if (d->relearn_count() != seen_relearns) {
        seen_relearns = d->relearn_count();
        std::printf("      t %6.1f relearn (inner count %lu) |c-c| %.2f\n", row.time_s,
                    static_cast<unsigned long>(seen_relearns), e);
      }
    }
    if (debug) {
      if (is_disturbed && !was_disturbed) episode_start = row.time_s, episode_max_residual = 0.0;
      if (is_disturbed)
        episode_max_residual = std::max(episode_max_residual, std::abs(verdict.residual_uT));
      if (!is_disturbed && was_disturbed)
        std::printf("      t %6.1f disturbed for %.2f s (max |residual| %.2f uT)\n", episode_start,
                    row.time_s - episode_start, episode_max_residual);
      if ((e > 0.5) != was_bad)
        std::printf("      t %6.1f offset error %s 0.5 uT (%.2f)\n", row.time_s,
                    e > 0.5 ? "leaves" : "enters", e);
      was_disturbed = is_disturbed;
      was_bad = e > 0.5;
    }
    run.final_offset_error_uT = e;
    if (row.truth.still == 1.0 && row.truth.has_heading() && std::abs(row.truth.y_up) < 0.8 &&
        row.time_s >= first_motion + 15.0) {
      const HeadingSolution est = SolveHeading(cal->estimate().Correct(m),
                                               row.sample.accel_device_mps2, options.heading);
      const HeadingSolution flo = SolveHeading(w_true * (m - c), row.sample.accel_device_mps2,
                                               options.heading);
      if (est.valid() && flo.valid()) {
        est_diff.push_back(WrapDeg(est.magnetic_heading_deg - row.truth.heading_deg));
        floor_diff.push_back(WrapDeg(flo.magnetic_heading_deg - row.truth.heading_deg));
      }
    }
  }
  if (debug) {
    const auto range = [](std::vector<double> v) {
      std::sort(v.begin(), v.end());
      return v.empty() ? std::string("none")
                       : std::to_string(v.size()) + " fits, median " +
                             std::to_string(v[v.size() / 2]).substr(0, 5) + " (" +
                             std::to_string(v.front()).substr(0, 5) + "-" +
                             std::to_string(v.back()).substr(0, 5) + ")";
    };
    std::printf("      dip: fits < 2 uT from the truth: dip sd fit/truth %s; >= 2 uT: %s; of the "
                "fits whose centre error differs from the held one's by > 0.5 uT (%d), the lower "
                "dip spread picks the nearer in %d\n",
                range(dip_near).c_str(), range(dip_far).c_str(), dip_decisive, dip_right);
  }
  run.settle_s = std::isnan(last_bad) ? 0.0 : last_bad - first_motion;
  run.settle_ellipsoid_s =
      std::isnan(last_bad_ellipsoid) ? 0.0 : last_bad_ellipsoid - first_motion;
  run.disturbed_share = static_cast<double>(disturbed) / static_cast<double>(rec.rows.size());
  run.head_raw_deg = RmsAboutMeanDeg(est_diff, floor_diff);
  run.floor_raw_deg = RmsAboutMeanDeg(floor_diff, floor_diff);
  run.scored = static_cast<int>(est_diff.size());
  const Eigen::Matrix3d w = cal->estimate().soft_iron_correction;
  run.w_error = (w - w_true / std::cbrt(w_true.determinant())).norm();
  run.deviation = SoftIronDeviation(w);
  return run;
}

// What the unmodified rows above can and cannot tell (one line per trial,
// "why:"). The scored rows are the rests (truth_still), and the RMS is
// taken about each method's own mean, so a constant offset or shape error
// at one rest cancels: where the scored rows are ONE rest span, the figure
// is the magnetometer noise at that pose carried through the correction,
// σ·g with the noise gain g = |Wᵀ e⊥| / |b_h| (b = W (m − c), b_h its
// horizontal part, e⊥ the horizontal unit vector across it; a per-axis
// isotropic σ): the method whose W lengthens b_h at that pose scores lower,
// whatever its accuracy. Printed: the number of rest spans, the gains of
// the stage's final (c, W), of the whole-trial ellipsoid (fitted over the
// rests too, the scored ones included: the table's own field at the rest,
// up to 3 uT per the data's README, enters its fit), of an ellipsoid over
// the moving rows only (the definition of the reference) and of the
// truth sphere; that ellipsoid's score, and how far the stage's final
// estimate ends from it.
void PrintBroadSoftIronWhy(const BenchOptions& options, const std::string& trial,
                           const ReplayRecording& rec, const std::vector<bool>& disturbed_row,
                           double first_motion, const EllipsoidFit& whole,
                           const CalibrationEstimate& stage, double stage_rms_deg) {
  const auto scored = [&](const ReplayRow& row) {
    return row.truth.still == 1.0 && row.truth.has_heading() && std::abs(row.truth.y_up) < 0.8 &&
           row.time_s >= first_motion + 15.0;
  };
  const auto moving = [&](size_t i) { return !disturbed_row[i] && rec.rows[i].truth.still == 0.0; };
  const EllipsoidFit moving_fit = FitEllipsoid(rec.rows, FitSphere(rec.rows, moving), moving);
  if (!moving_fit.ok() || !whole.ok()) return;
  const auto gain_deg_per_uT = [&](const Eigen::Matrix3d& w, const Eigen::Vector3d& c) {
    double sum = 0.0;
    int n = 0;
    for (const ReplayRow& row : rec.rows) {
      if (!scored(row)) continue;
      const Eigen::Vector3d up = row.sample.accel_device_mps2.normalized();
      const Eigen::Vector3d b = w * (row.sample.mag_device_uT - c);
      const Eigen::Vector3d b_h = b - up * up.dot(b);
      const Eigen::Vector3d across = up.cross(b_h).normalized();
      const double g = (w.transpose() * across).norm() / b_h.norm();
      sum += g * g, ++n;
    }
    return n > 0 ? std::sqrt(sum / n) * 180.0 / M_PI : NAN;
  };
  int spans = 0;
  double last_scored_s = -INFINITY;
  std::vector<double> moving_diff, truth_diff;
  for (const ReplayRow& row : rec.rows) {
    if (!scored(row)) continue;
    if (row.time_s - last_scored_s > 0.5) ++spans;
    last_scored_s = row.time_s;
    const HeadingSolution h = SolveHeading(
        moving_fit.correction * (row.sample.mag_device_uT - moving_fit.center_uT),
        row.sample.accel_device_mps2, options.heading);
    const HeadingSolution t = SolveHeading(row.sample.mag_device_uT - row.truth.offset_uT,
                                           row.sample.accel_device_mps2, options.heading);
    if (!h.valid() || !t.valid()) continue;
    moving_diff.push_back(WrapDeg(h.magnetic_heading_deg - row.truth.heading_deg));
    truth_diff.push_back(WrapDeg(t.magnetic_heading_deg - row.truth.heading_deg));
  }
  // RMS about a mean: the method's own (as the line above), or the truth
  // sphere's (the BROAD table's head_raw: its north is the sphere's).
  const double moving_rms = RmsAboutMeanDeg(moving_diff, moving_diff);
  // The moving rows' ellipsoid with a standing magnet's rows trimmed the
  // way the truth column's sphere is (5 rounds dropping rows whose
  // | |W (m − c)| − median | exceeds 3 times the median of it): how far from
  // a sphere the recording itself is, magnets aside.
  std::vector<bool> kept(rec.rows.size());
  for (size_t i = 0; i < rec.rows.size(); ++i) kept[i] = moving(i);
  EllipsoidFit trimmed = moving_fit;
  for (int round = 0; round < 5 && trimmed.ok(); ++round) {
    std::vector<double> radius(rec.rows.size()), kept_radius;
    for (size_t i = 0; i < rec.rows.size(); ++i) {
      radius[i] = (trimmed.correction * (rec.rows[i].sample.mag_device_uT - trimmed.center_uT)).norm();
      if (kept[i]) kept_radius.push_back(radius[i]);
    }
    if (kept_radius.empty()) break;
    std::nth_element(kept_radius.begin(), kept_radius.begin() + kept_radius.size() / 2,
                     kept_radius.end());
    const double median_radius = kept_radius[kept_radius.size() / 2];
    std::vector<double> residual;
    for (size_t i = 0; i < rec.rows.size(); ++i)
      if (kept[i]) residual.push_back(std::abs(radius[i] - median_radius));
    std::nth_element(residual.begin(), residual.begin() + residual.size() / 2, residual.end());
    const double median_residual = residual[residual.size() / 2];
    for (size_t i = 0; i < rec.rows.size(); ++i)
      kept[i] = moving(i) && std::abs(radius[i] - median_radius) <= 3.0 * median_residual;
    trimmed = FitEllipsoid(rec.rows, FitSphere(rec.rows, [&](size_t i) { return kept[i]; }),
                           [&](size_t i) { return kept[i]; });
  }
  const Eigen::Vector3d& truth = rec.rows.back().truth.offset_uT;
  std::printf("      %s why: |W/cbrt(det W) - I|_F of the moving rows' ellipsoid %.4f, "
              "trimmed as the truth column %.4f (stage %.4f); the trimmed one's centre %.3f uT "
              "from the truth column (stage %.3f)\n",
              trial.c_str(), SoftIronDeviation(moving_fit.correction),
              trimmed.ok() ? SoftIronDeviation(trimmed.correction) : NAN,
              SoftIronDeviation(stage.soft_iron_correction),
              trimmed.ok() ? (trimmed.center_uT - truth).norm() : NAN,
              (stage.offset_uT - truth).norm());
  std::printf("      %s why: scored rows in %d rest span(s); noise gain there (deg per uT of noise) "
              "stage %.3f, whole-trial ellipsoid %.3f, moving-rows ellipsoid %.3f, truth sphere "
              "%.3f; moving-rows ellipsoid %.3f deg (stage %+.3f); the stage ends %.3f uT and "
              "|W - W_mov|_F %.4f from it\n",
              trial.c_str(), spans, gain_deg_per_uT(stage.soft_iron_correction, stage.offset_uT),
              gain_deg_per_uT(whole.correction, whole.center_uT),
              gain_deg_per_uT(moving_fit.correction, moving_fit.center_uT),
              gain_deg_per_uT(Eigen::Matrix3d::Identity(), truth), moving_rms,
              stage_rms_deg - moving_rms, (stage.offset_uT - moving_fit.center_uT).norm(),
              (stage.soft_iron_correction - moving_fit.correction).norm());
  std::printf("      %s why: the moving rows' ellipsoid held fixed, about the truth sphere's "
              "north (the BROAD table's head_raw) %.3f deg, its centre %.3f uT from the truth "
              "column\n",
              trial.c_str(), RmsAboutMeanDeg(moving_diff, truth_diff),
              (moving_fit.center_uT - truth).norm());
}

void RunBroadSoftIron(const BenchOptions& options) {
  std::printf("\n== BROAD with an injected soft iron (%s): m' = c + S (m - c) about the "
              "recording's own centre; stage on vs sphere only ==\n", options.broad_dir.c_str());
  const char* files[] = {"03_undisturbed_slow_rotation_C.csv",
                         "05_undisturbed_slow_rotation_with_breaks_B.csv",
                         "21_undisturbed_fast_combined.csv",
                         "29_disturbed_stationary_magnet_B.csv",
                         "34_disturbed_attached_magnet_3cm.csv"};
  std::printf("%-6s %-6s %-6s %10s %11s %10s %10s %10s %9s %8s %10s %9s\n", "trial", "cond",
              "stage", "settle_s", "disturbed%", "head_raw", "floor_raw", "diff", "|W-Wt|",
              "final_uT", "settle_ell", "ell_uT");
  for (int f = 0; f < 3; ++f) {
    ReplayRecording rec;
    std::string error;
    if (!ReadReplayFile(options.broad_dir + "/" + files[f], &rec, &error)) {
      std::fprintf(stderr, "compass-bench: %s\n", error.c_str());
      continue;
    }
    const std::string trial(files[f], 2);
    for (int k = 0; k < 2; ++k) {
      const double condition = k == 0 ? 1.15 : 1.30;
      const Eigen::Matrix3d s = InjectedSoftIron(condition, k);
      for (bool on : {true, false}) {
        if (on && std::getenv("COMPASS_BENCH_SOFT_IRON_DEBUG") != nullptr)
          std::printf("    trial %s cond %.2f, stage on:\n", trial.c_str(), condition);
        const BroadSoftIronRun r = RunBroadSoftIronTrial(options, rec, s, on);
        std::printf("%-6s %-6.2f %-6s %10.1f %11.2f %10.3f %10.3f %+10.3f %9.4f %8.3f %10.1f "
                    "%9.3f\n",
                    trial.c_str(), condition, on ? "on" : "sphere", r.settle_s,
                    100.0 * r.disturbed_share, r.head_raw_deg, r.floor_raw_deg,
                    r.head_raw_deg - r.floor_raw_deg, r.w_error, r.final_offset_error_uT,
                    r.settle_ellipsoid_s, r.ellipsoid_to_truth_uT);
      }
    }
  }
  std::printf("  settle_s: seconds from the first motion until the offset stays within 0.5 uT "
              "of the truth; disturbed%%: samples in state 'disturbed'; head_raw: per-sample "
              "heading RMS on the BROAD table's scored rows; floor_raw: the known correction "
              "W = S^-1 about the truth offset; settle_ell: the same as settle_s against the centre of an "
              "ellipsoid fitted over the distorted trial's moving rows, ell_uT: that centre's distance "
              "from the truth\n");
  std::printf("  unmodified trials, stage on (per-sample heading RMS, scored rows):\n");
  for (const char* file : files) {
    ReplayRecording rec;
    std::string error;
    if (!ReadReplayFile(options.broad_dir + "/" + file, &rec, &error)) continue;
    const std::string trial(file, 2);
    std::vector<bool> disturbed_row;
    FindOffsetDisturbances(rec.rows, &disturbed_row);
    const EllipsoidFit ellipsoid = FitEllipsoid(
        rec.rows, FitSphere(rec.rows, [&](size_t i) { return !disturbed_row[i]; }),
        [&](size_t i) { return !disturbed_row[i]; });
    BenchOptions o = options;
    o.calibrator.soft_iron.enabled = true;
    auto cal = Make(o, CalibratorMode::kRls);
    VerticalFieldMonitor monitor(options.vertical_check);
    double first_motion = NAN;
    std::vector<double> est, ell, tru;
    const bool debug = std::getenv("COMPASS_BENCH_SOFT_IRON_DEBUG") != nullptr;
    uint64_t seen_fits = 0;
    for (const ReplayRow& row : rec.rows) {
      AddMonitored(cal.get(), &monitor, row.time_s, row.sample.mag_device_uT,
                   row.sample.accel_device_mps2);
      if (std::isnan(first_motion) && row.truth.still == 0.0) first_motion = row.time_s;
      if (const SoftIronCalibrator* d = debug ? AsSoftIron(*cal) : nullptr;
          d != nullptr && d->soft_iron_fits() != seen_fits) {
        seen_fits = d->soft_iron_fits();
        const EllipsoidFitResult& f = d->last_fit();
        std::printf("      %s t %.1f: n %d cov %.2f sigma %.4f F %.0f rms %.2f/%.2f noise %.2f "
                    "'%s' |c_fit - c_true| %.2f |c - c_true| %.2f adoptions %lu\n",
                    trial.c_str(), row.time_s, f.samples, f.coverage, f.shape_sigma, f.f_ratio,
                    f.rms_ellipsoid_uT, f.rms_sphere_uT, f.noise_uT, f.why_not,
                    (f.offset_uT - row.truth.offset_uT).norm(),
                    (cal->estimate().offset_uT - row.truth.offset_uT).norm(),
                    static_cast<unsigned long>(d->soft_iron_adoptions()));
      }
      if (!(row.truth.still == 1.0 && row.truth.has_heading() && std::abs(row.truth.y_up) < 0.8 &&
            row.time_s >= first_motion + 15.0))
        continue;
      const Eigen::Vector3d& a = row.sample.accel_device_mps2;
      const HeadingSolution e = SolveHeading(cal->estimate().Correct(row.sample.mag_device_uT), a,
                                             options.heading);
      const HeadingSolution t =
          SolveHeading(row.sample.mag_device_uT - row.truth.offset_uT, a, options.heading);
      const HeadingSolution l =
          ellipsoid.ok() ? SolveHeading(ellipsoid.correction *
                                            (row.sample.mag_device_uT - ellipsoid.center_uT),
                                        a, options.heading)
                         : HeadingSolution{};
      if (!e.valid() || !t.valid()) continue;
      est.push_back(WrapDeg(e.magnetic_heading_deg - row.truth.heading_deg));
      tru.push_back(WrapDeg(t.magnetic_heading_deg - row.truth.heading_deg));
      if (l.valid()) ell.push_back(WrapDeg(l.magnetic_heading_deg - row.truth.heading_deg));
    }
    auto rms_self = [](const std::vector<double>& d) { return RmsAboutMeanDeg(d, d); };
    const SoftIronCalibrator* si = AsSoftIron(*cal);
    std::printf("    trial %s: stage %.3f deg, whole-trial ellipsoid %.3f (diff %+.3f), truth "
                "sphere %.3f (diff %+.3f); |W/cbrt(det W) - I|_F %.4f; adoptions %lu, "
                "fallbacks %lu\n",
                trial.c_str(), rms_self(est), rms_self(ell), rms_self(est) - rms_self(ell),
                rms_self(tru), rms_self(est) - rms_self(tru),
                SoftIronDeviation(cal->estimate().soft_iron_correction),
                si ? static_cast<unsigned long>(si->soft_iron_adoptions()) : 0ul,
                si ? static_cast<unsigned long>(si->soft_iron_fallbacks()) : 0ul);
    PrintBroadSoftIronWhy(options, trial, rec, disturbed_row, first_motion, ellipsoid,
                          cal->estimate(), rms_self(est));
  }
}

#endif  // COMPASSD_TOOLS_BENCH_SOFT_IRON_H_
