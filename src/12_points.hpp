// Without exceptions nanoflann cannot be compiled (it throws): use nuc's own index then.
#if !defined(NUC_NO_NANOFLANN) && !(defined(__cpp_exceptions) || defined(__EXCEPTIONS) || defined(_CPPUNWIND))
#define NUC_NO_NANOFLANN
#endif

namespace nuc {

// [SECTION] Point index: exact nearest neighbour, no exceptions (NUC_NO_NANOFLANN)
/// A static kd-tree over 3-D points for exact nearest-neighbour queries. It exists so that
/// nuc can be built without nanoflann (which throws, and so cannot be compiled with
/// -fno-exceptions): define NUC_NO_NANOFLANN and the stages that use a kd-tree use this.
/// Build O(n log n) (median splits on the widest axis), query O(log n) typical, no
/// recursion, no allocation per query. Immutable after build: concurrent queries are safe.
/// Ties (equal squared distances) go to the lowest point index, so results do not depend
/// on the tree's shape.
class PointTree {
 public:
  void build(const std::vector<Vec3>& points);
  size_t size() const { return pts_.size(); }
  /// Index of the point nearest to q (squared distance in *dist2 if given); -1 if empty.
  /// Distances are ((dx*dx + dy*dy) + dz*dz), the order nanoflann's L2 adaptor uses.
  Index nearest(const Vec3& q, double* dist2 = nullptr) const;

 private:
  struct Node {
    double split = 0;       // inner: the splitting coordinate
    Index first = 0, count = 0;  // leaf: points order_[first, first + count)
    Index left = kNone, right = kNone;
    int axis = -1;          // -1: leaf
  };
  std::vector<Vec3> pts_;
  std::vector<Index> order_;
  std::vector<Node> nodes_;
};

}  // namespace nuc

//@@IMPLEMENTATION
namespace nuc {

void PointTree::build(const std::vector<Vec3>& points) {
  pts_ = points;
  nodes_.clear();
  const Index n = Index(pts_.size());
  order_.resize(size_t(n));
  for (Index i = 0; i < n; ++i) order_[size_t(i)] = i;
  if (n == 0) return;
  nodes_.reserve(2 * size_t(n) / 4 + 2);
  nodes_.push_back(Node{});
  nodes_[0].count = n;
  std::vector<Index> stack{0};
  while (!stack.empty()) {
    const Index ni = stack.back();
    stack.pop_back();
    Node node = nodes_[size_t(ni)];
    if (node.count > 8) {
      Eigen::AlignedBox3d box;
      box.setEmpty();
      for (Index k = node.first; k < node.first + node.count; ++k) box.extend(pts_[size_t(order_[size_t(k)])]);
      int axis = 0;
      (box.max() - box.min()).maxCoeff(&axis);
      const Index mid = node.first + node.count / 2;
      auto less = [&](Index a, Index b) {
        const double ca = pts_[size_t(a)][axis], cb = pts_[size_t(b)][axis];
        return ca < cb || (ca == cb && a < b);
      };
      std::nth_element(order_.begin() + node.first, order_.begin() + mid, order_.begin() + node.first + node.count,
                       less);
      node.axis = axis;
      node.split = pts_[size_t(order_[size_t(mid)])][axis];
      Node l, r;
      l.first = node.first; l.count = mid - node.first;
      r.first = mid; r.count = node.first + node.count - mid;
      node.left = Index(nodes_.size()); nodes_.push_back(l);
      node.right = Index(nodes_.size()); nodes_.push_back(r);
      stack.push_back(node.right);
      stack.push_back(node.left);
    }
    nodes_[size_t(ni)] = node;
  }
}

Index PointTree::nearest(const Vec3& q, double* dist2) const {
  Index best = kNone;
  double bd = std::numeric_limits<double>::infinity();
  if (nodes_.empty()) {
    if (dist2) *dist2 = bd;
    return best;
  }
  // (node, squared distance from q to the node's half-space bound); depth <= log2(n) + 1
  struct Item { Index node; double d2; };
  Item stack[128];
  int sp = 0;
  stack[sp++] = Item{0, 0.0};
  while (sp > 0) {
    const Item it = stack[--sp];
    if (it.d2 > bd) continue;  // equal may still hold a lower index
    const Node& nd = nodes_[size_t(it.node)];
    if (nd.axis < 0) {
      for (Index k = nd.first; k < nd.first + nd.count; ++k) {
        const Index i = order_[size_t(k)];
        const Vec3& p = pts_[size_t(i)];
        const double dx = q.x() - p.x(), dy = q.y() - p.y(), dz = q.z() - p.z();
        const double d = (dx * dx + dy * dy) + dz * dz;
        if (d < bd || (d == bd && i < best)) { bd = d; best = i; }
      }
      continue;
    }
    const double diff = q[nd.axis] - nd.split;
    const Index near_child = diff < 0 ? nd.left : nd.right, far_child = diff < 0 ? nd.right : nd.left;
    if (sp + 2 > 128) continue;  // cannot happen: median splits keep the depth logarithmic
    stack[sp++] = Item{far_child, std::max(it.d2, diff * diff)};
    stack[sp++] = Item{near_child, it.d2};
  }
  if (dist2) *dist2 = bd;
  return best;
}

}  // namespace nuc
