namespace nuc {

// [SECTION] Baselines: boustrophedon and spiral in the chart (paper Sec. V-A)
enum class BaselineKind : int { boustrophedon = 0, spiral = 1 };
const char* baseline_name(BaselineKind k) noexcept;
/// Parses "boustrophedon" / "zigzag" and "spiral"; false if unknown.
bool parse_baseline_kind(const std::string& name, BaselineKind& out);

struct BaselineParams {
  Tool tool;
  /// Passes (boustrophedon) or loops (spiral); 0 = the paper's rule (see below).
  int count = 0;
  int max_count = 400;       ///< upper end of the rule's search
  double step = 0;           ///< 3-D waypoint spacing along the path; 0 = r / 5
  ResampleParams resample;   ///< how the rule's coverage test resamples (as evaluate_coverage)
  /// A surface without a (u, v) chart (a mesh, the frontal bunny) gets one: a trimmed
  /// B-spline fitted (fit_bspline, default FitParams) to its tessellation at edge r / 2;
  /// the path is laid out in that chart, then every waypoint is put on the surface itself
  /// (closest point, the surface's normal). Disk-like patches only (fit_bspline's rule).
  /// false: such surfaces give Code::unsupported.
  bool fit_chart = true;
};

struct BaselineInfo {
  int count = 0;            ///< passes or loops used
  double spacing = 0;       ///< pass spacing / spiral pitch in the chart (chart units)
  int rule_evaluations = 0; ///< paths evaluated by the rule
  bool fitted_chart = false;   ///< laid out in a fitted B-spline chart (BaselineParams::fit_chart)
  double fit_max_distance = 0; ///< that fit's largest distance to the surface's vertices
};

/// Boustrophedon in the chart: `count` passes along u at v_i = v0 + (i + 1/2) dv / count
/// over the chart box [u0, u1] x [v0, v0 + dv], each clipped to the domain (a pass with
/// several inside intervals is split), alternating in direction, consecutive passes
/// joined by the straight chart line between their ends (on a square: along the border).
/// A join that would leave the domain starts a new path segment instead. Waypoints are
/// lifted with Surface::eval (position and normal), about `step` apart in 3-D.
///
/// The paper's rule for the count (params.count = 0): the largest count that avoids
/// repeated coverage at the centre of the surface. Precisely: count = 1, 2, ... is tried
/// until, for the first time, a test point has n(q) >= 2 (coverage counts of
/// coverage_counts(), same contact model and resampling as evaluate_coverage); the count
/// before that is used (1 if even 1 fails; max_count if none fails). The test points are
/// the surface points at a chart grid centred on the chart box's centre c: u within
/// +-min(dv/count, du/4), v within +-dv/count (one pass spacing: the two or three passes
/// nearest the centre, away from the turns), 11 x 41 points, those inside the domain.
///
/// Errors: Code::unsupported for a surface without a chart (or without chart_bounds())
/// when fit_chart is false or the fit fails (its reason in the message);
/// Code::invalid_argument for a bad tool, count < 0, step < 0 / NaN.
Status boustrophedon_path(const Surface& surface, const BaselineParams& params, Path& out,
                          BaselineInfo* info = nullptr);

/// Archimedean spiral in the chart around the chart box's centre c, rho = p theta / (2 pi)
/// from rho = 0 out to R_in, the largest radius whose circle around c is inside the
/// domain (found along 64 rays), with count = R_in / p loops; lifted as above (one
/// segment). On the square saddles the corners outside the inscribed circle stay
/// uncovered, as in the paper's spiral. Count rule as for boustrophedon_path(), with
/// test points on the annulus p/2 <= |uv - c| <= min(3p/2, R_in) (24 angles x 9 radii):
/// the gap between the loop nearest the centre and its neighbours, without the spiral's
/// start where it curls into the centre.
Status spiral_path(const Surface& surface, const BaselineParams& params, Path& out, BaselineInfo* info = nullptr);

/// Either of the above.
Status baseline_path(BaselineKind kind, const Surface& surface, const BaselineParams& params, Path& out,
                     BaselineInfo* info = nullptr);

}  // namespace nuc
//@@IMPLEMENTATION
namespace nuc {

const char* baseline_name(BaselineKind k) noexcept {
  switch (k) {
    case BaselineKind::boustrophedon: return "boustrophedon";
    case BaselineKind::spiral: return "spiral";
  }
  return "unknown";
}

bool parse_baseline_kind(const std::string& s, BaselineKind& out) {
  if (s == "boustrophedon" || s == "zigzag") { out = BaselineKind::boustrophedon; return true; }
  if (s == "spiral") { out = BaselineKind::spiral; return true; }
  return false;
}

namespace detail {

inline Status check_baseline(const Surface& s, const BaselineParams& p, Eigen::AlignedBox2d& box) {
  if (!s.has_chart())
    return error(Code::unsupported, "baseline: surface '" + s.name() +
                                        "' has no (u, v) chart (fit a B-spline surface to get one)");
  box = s.chart_bounds();
  if (box.isEmpty() || !(box.sizes().minCoeff() > 0) || !std::isfinite(box.sizes().maxCoeff()))
    return error(Code::unsupported, "baseline: surface '" + s.name() + "' reports no chart_bounds()");
  if (!tool_ok(p.tool)) return tool_error(p.tool);
  if (p.count < 0) return error(Code::invalid_argument, "baseline: count must be >= 0 (0 = the paper's rule)");
  if (p.max_count < 1) return error(Code::invalid_argument, "baseline: max_count must be >= 1");
  if (!(p.step >= 0) || !std::isfinite(p.step)) return error(Code::invalid_argument, "baseline: step must be >= 0 and finite");
  return Status::Ok();
}

// Appends lifted waypoints along the chart segment a -> b, about `step` apart in 3-D
// (the first point only if `with_first`).
inline void lift_segment(const Surface& s, const Vec2& a, const Vec2& b, double step, bool with_first, Path& out) {
  const Vec2 d = b - a;
  auto push = [&](const Vec2& uv) {
    const SurfacePoint sp = s.eval(uv);
    Waypoint w;
    w.position = sp.position;
    w.normal = sp.normal;
    out.waypoints.push_back(w);
  };
  if (with_first) push(a);
  if (!(d.norm() > 0)) return;
  double t = 0;
  for (int guard = 0; guard < 10000000; ++guard) {
    Vec3 su, sv;
    s.eval(a + t * d, &su, &sv);
    const double speed = (su * d.x() + sv * d.y()).norm();
    const double dt = speed > 0 ? step / speed : 1.0;
    t += std::max(dt, 1e-9);
    if (t >= 1 - 1e-9) break;
    push(a + t * d);
  }
  push(b);
}

// Inside intervals of the chart segment a -> b (t in [0, 1]), by marching and bisection.
inline std::vector<std::pair<double, double>> inside_intervals(const Surface& s, const Vec2& a, const Vec2& b) {
  std::vector<std::pair<double, double>> out;
  const int n = 512;
  auto in = [&](double t) { return s.chart_contains(a + t * (b - a)); };
  auto refine = [&](double lo, double hi, bool lo_in) {  // the transition in (lo, hi)
    for (int it = 0; it < 60; ++it) {
      const double mid = 0.5 * (lo + hi);
      if (in(mid) == lo_in) lo = mid; else hi = mid;
    }
    return lo_in ? lo : hi;  // stay on the inside
  };
  bool prev = in(0);
  double start = 0;
  for (int i = 1; i <= n; ++i) {
    const double t = double(i) / n;
    const bool cur = in(t);
    if (cur != prev) {
      const double x = refine(double(i - 1) / n, t, prev);
      if (cur) start = x; else out.push_back({start, x});
    }
    prev = cur;
  }
  if (prev) out.push_back({start, 1.0});
  std::vector<std::pair<double, double>> kept;
  for (const auto& iv : out)
    if (iv.second - iv.first > 1e-9) kept.push_back(iv);
  return kept;
}

inline bool chart_line_inside(const Surface& s, const Vec2& a, const Vec2& b) {
  for (int i = 0; i <= 64; ++i)
    if (!s.chart_contains(a + (b - a) * (double(i) / 64))) return false;
  return true;
}

inline Status build_boustrophedon(const Surface& s, const Eigen::AlignedBox2d& box, int count, double step, Path& out) {
  out.clear();
  const Vec2 lo = box.min(), hi = box.max();
  const double dv = hi.y() - lo.y();
  bool have_prev = false;
  Vec2 prev_end = Vec2::Zero();
  for (int i = 0; i < count; ++i) {
    const double v = lo.y() + (i + 0.5) * dv / count;
    const bool forward = i % 2 == 0;
    const Vec2 a(forward ? lo.x() : hi.x(), v), b(forward ? hi.x() : lo.x(), v);
    for (const auto& iv : inside_intervals(s, a, b)) {
      const Vec2 p = a + iv.first * (b - a), q = a + iv.second * (b - a);
      if (have_prev) {
        if (chart_line_inside(s, prev_end, p)) {
          lift_segment(s, prev_end, p, step, false, out);
          lift_segment(s, p, q, step, false, out);
        } else {
          out.end_segment();
          lift_segment(s, p, q, step, true, out);
        }
      } else {
        lift_segment(s, p, q, step, true, out);
      }
      have_prev = true;
      prev_end = q;
    }
  }
  out.end_segment();
  if (out.size() < 2) return error(Code::unsupported, "boustrophedon: the chart domain of '" + s.name() + "' is empty");
  return Status::Ok();
}

inline double inscribed_radius(const Surface& s, const Vec2& c, const Eigen::AlignedBox2d& box) {
  const double reach = box.diagonal().norm();
  double best = reach;
  for (int k = 0; k < 64; ++k) {
    const double th = 6.28318530717958647692 * k / 64;
    const Vec2 dir(std::cos(th), std::sin(th));
    if (!s.chart_contains(c)) return 0;
    // march out, then bisect the first exit
    const int n = 256;
    double inside = 0;
    for (int i = 1; i <= n; ++i) {
      const double r = reach * i / n;
      if (!s.chart_contains(c + r * dir)) {
        double a = inside, b = r;
        for (int it = 0; it < 60; ++it) {
          const double m = 0.5 * (a + b);
          if (s.chart_contains(c + m * dir)) a = m; else b = m;
        }
        inside = a;
        break;
      }
      inside = r;
    }
    best = std::min(best, inside);
  }
  return best;
}

inline Status build_spiral(const Surface& s, const Vec2& c, double R, int loops, double step, Path& out) {
  out.clear();
  if (!(R > 0)) return error(Code::unsupported, "spiral: the chart centre of '" + s.name() + "' is not inside its domain");
  const double two_pi = 6.28318530717958647692;
  const double theta_end = two_pi * loops, b = R / theta_end;  // rho = b theta
  double th = 0;
  for (int guard = 0; guard < 100000000; ++guard) {
    const double rho = b * th;
    const Vec2 uv = c + rho * Vec2(std::cos(th), std::sin(th));
    Vec3 su, sv;
    const SurfacePoint sp = s.eval(uv, &su, &sv);
    Waypoint w;
    w.position = sp.position;
    w.normal = sp.normal;
    out.waypoints.push_back(w);
    if (th >= theta_end) break;
    const Vec2 duv(b * std::cos(th) - rho * std::sin(th), b * std::sin(th) + rho * std::cos(th));
    const double speed = (su * duv.x() + sv * duv.y()).norm();
    th = std::min(theta_end, th + (speed > 0 ? step / speed : 1e-3));
  }
  out.end_segment();
  return Status::Ok();
}

// max n(q) over the test points for a candidate path
inline Status max_count_at(const Surface& s, const Path& path, const BaselineParams& p, const std::vector<Vec3>& pts,
                           int& mx) {
  mx = 0;
  DensePoses poses;
  if (Status st = resample_path(s, path, p.tool, p.resample, poses); !st) return st;
  std::vector<int> counts;
  if (Status st = coverage_counts(poses, p.tool, pts, counts); !st) return st;
  for (int c : counts) mx = std::max(mx, c);
  return Status::Ok();
}

// The paper's rule: largest count before the first with repeated coverage at the centre.
template <class Build, class Points>
Status count_rule(const Surface& s, const BaselineParams& p, Build&& build, Points&& points, int& count, int& evaluations) {
  count = 1;
  evaluations = 0;
  for (int n = 1; n <= p.max_count; ++n) {
    Path path;
    if (Status st = build(n, path); !st) return st;
    int mx = 0;
    ++evaluations;
    if (path.size() >= 2 && path.length() > 0) {
      if (Status st = max_count_at(s, path, p, points(n), mx); !st) return st;
    }
    if (mx >= 2) break;
    count = n;
  }
  return Status::Ok();
}

inline std::vector<Vec3> lifted(const Surface& s, const std::vector<Vec2>& uvs) {
  std::vector<Vec3> out;
  for (const Vec2& uv : uvs)
    if (s.chart_contains(uv)) out.push_back(s.eval(uv).position);
  return out;
}

}  // namespace detail

namespace detail {
// A surface without a chart: lay the baseline out in a B-spline fitted to it, then put
// the waypoints on the surface itself (BaselineParams::fit_chart).
inline Status baseline_on_fit(BaselineKind kind, const Surface& s, const BaselineParams& p, Path& out,
                              BaselineInfo* info) {
  if (!tool_ok(p.tool)) return tool_error(p.tool);
  Mesh mesh;
  if (Status st = s.tessellate(p.tool.radius / 2, mesh); !st) return st;
  BSplineSurface chart;
  FitReport report;
  if (Status st = fit_bspline(mesh, FitParams(), chart, &report); !st)
    return error(Code::unsupported, "baseline: surface '" + s.name() +
                                        "' has no (u, v) chart and fitting a B-spline to it failed: " + st.message);
  BaselineParams q = p;
  q.fit_chart = false;
  if (Status st = baseline_path(kind, chart, q, out, info); !st) return st;
  for (Waypoint& w : out.waypoints) {
    const SurfacePoint sp = s.closest_point(w.position);
    w.position = sp.position;
    w.normal = sp.normal;
  }
  if (info) {
    info->fitted_chart = true;
    info->fit_max_distance = report.max_distance;
  }
  return Status::Ok();
}
}  // namespace detail

Status boustrophedon_path(const Surface& s, const BaselineParams& p, Path& out, BaselineInfo* info) {
  out.clear();
  if (!s.has_chart() && p.fit_chart) return detail::baseline_on_fit(BaselineKind::boustrophedon, s, p, out, info);
  Eigen::AlignedBox2d box;
  if (Status st = detail::check_baseline(s, p, box); !st) return st;
  const double step = p.step > 0 ? p.step : p.tool.radius / 5;
  const Vec2 c = box.center();
  const double du = box.sizes().x(), dv = box.sizes().y();
  auto build = [&](int n, Path& path) { return detail::build_boustrophedon(s, box, n, step, path); };
  auto points = [&](int n) {
    const double spacing = dv / n, wu = std::min(spacing, 0.25 * du);
    std::vector<Vec2> uv;
    for (int i = 0; i <= 10; ++i)
      for (int j = 0; j <= 40; ++j) uv.push_back(c + Vec2(-wu + 2 * wu * i / 10, -spacing + 2 * spacing * j / 40));
    return detail::lifted(s, uv);
  };
  int count = p.count, evaluations = 0;
  if (count == 0)
    if (Status st = detail::count_rule(s, p, build, points, count, evaluations); !st) return st;
  if (Status st = build(count, out); !st) return st;
  if (info) *info = BaselineInfo{count, dv / count, evaluations, false, 0};
  return Status::Ok();
}

Status spiral_path(const Surface& s, const BaselineParams& p, Path& out, BaselineInfo* info) {
  out.clear();
  if (!s.has_chart() && p.fit_chart) return detail::baseline_on_fit(BaselineKind::spiral, s, p, out, info);
  Eigen::AlignedBox2d box;
  if (Status st = detail::check_baseline(s, p, box); !st) return st;
  const double step = p.step > 0 ? p.step : p.tool.radius / 5;
  const Vec2 c = box.center();
  const double R = detail::inscribed_radius(s, c, box);
  auto build = [&](int n, Path& path) { return detail::build_spiral(s, c, R, n, step, path); };
  auto points = [&](int n) {
    const double pitch = R / n, r0 = 0.5 * pitch, r1 = std::min(1.5 * pitch, R);
    std::vector<Vec2> uv;
    for (int i = 0; i < 24; ++i) {
      const double th = 6.28318530717958647692 * i / 24;
      for (int j = 0; j <= 8; ++j) uv.push_back(c + (r0 + (r1 - r0) * j / 8) * Vec2(std::cos(th), std::sin(th)));
    }
    return detail::lifted(s, uv);
  };
  int count = p.count, evaluations = 0;
  if (count == 0)
    if (Status st = detail::count_rule(s, p, build, points, count, evaluations); !st) return st;
  if (Status st = build(count, out); !st) return st;
  if (info) *info = BaselineInfo{count, R / count, evaluations, false, 0};
  return Status::Ok();
}

Status baseline_path(BaselineKind kind, const Surface& s, const BaselineParams& p, Path& out, BaselineInfo* info) {
  return kind == BaselineKind::spiral ? spiral_path(s, p, out, info) : boustrophedon_path(s, p, out, info);
}

}  // namespace nuc
