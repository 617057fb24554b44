namespace nuc {

// [SECTION] Surfaces: the one interface every downstream stage sees
/// A point on a surface with its unit normal; uv is set on charted surfaces and
/// face on mesh surfaces.
struct SurfacePoint {
  Vec3 position = Vec3::Zero();
  Vec3 normal = Vec3::UnitZ();
  Vec2 uv = Vec2(std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::quiet_NaN());
  Index face = kNone;
};

/// Analytic surfaces, fitted B-splines and meshes all implement this. Implementations
/// are immutable after construction, so const calls may run from several threads.
class Surface {
 public:
  virtual ~Surface() = default;
  virtual std::string name() const = 0;
  /// Foot point of q on the surface (its closest point) with the unit normal there.
  virtual SurfacePoint closest_point(const Vec3& q) const = 0;
  /// n area-uniform random points, the same for the same seed on every platform.
  virtual void sample(size_t n, uint64_t seed, std::vector<SurfacePoint>& out) const = 0;
  virtual double area() const = 0;
  virtual Eigen::AlignedBox3d bounds() const = 0;
  /// A triangle mesh of the surface with edges of about `edge_length` (mesh units).
  virtual Status tessellate(double edge_length, Mesh& out) const = 0;

  // Optional (u, v) chart: the trimmed parameter domain of a parametric surface.
  virtual bool has_chart() const { return false; }
  /// True if uv lies in the (trimmed) domain.
  virtual bool chart_contains(const Vec2& uv) const { (void)uv; return false; }
  /// Point, first derivatives and unit normal at uv (uv inside the domain).
  virtual SurfacePoint eval(const Vec2& uv, Vec3* du = nullptr, Vec3* dv = nullptr) const {
    (void)uv; (void)du; (void)dv; return SurfacePoint{};
  }
};

}  // namespace nuc
