#include "cast/geometry/distance_field.hpp"

#include "cast/geometry/triangle_tree.hpp"

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstring>
#include <deque>
#include <fstream>
#include <functional>
#include <iomanip>
#include <map>
#include <sstream>
#include <thread>
#include <utility>

namespace cast::geometry {
namespace {

// Inclusive range of node indices.
struct IndexBox {
  Eigen::Vector3i lo = Eigen::Vector3i::Zero();
  Eigen::Vector3i hi = Eigen::Vector3i::Constant(-1);

  bool empty() const { return (hi.array() < lo.array()).any(); }
  Eigen::Vector3i size() const { return (hi - lo).array() + 1; }
  std::size_t count() const {
    if (empty()) return 0;
    const Eigen::Vector3i s = size();
    return static_cast<std::size_t>(s.x()) * static_cast<std::size_t>(s.y()) *
           static_cast<std::size_t>(s.z());
  }
  std::size_t local(int i, int j, int k) const {
    const Eigen::Vector3i s = size();
    return static_cast<std::size_t>(i - lo.x()) +
           static_cast<std::size_t>(s.x()) *
               (static_cast<std::size_t>(j - lo.y()) +
                static_cast<std::size_t>(s.y()) * static_cast<std::size_t>(k - lo.z()));
  }
  bool contains(int i, int j, int k) const {
    return i >= lo.x() && i <= hi.x() && j >= lo.y() && j <= hi.y() && k >= lo.z() && k <= hi.z();
  }
  IndexBox intersection(const IndexBox& other) const {
    return {lo.cwiseMax(other.lo), hi.cwiseMin(other.hi)};
  }
};

// 64-bit FNV-1a: the cache key of a field (not a security hash).
class Fnv1a {
 public:
  void bytes(const void* data, std::size_t size) {
    const auto* p = static_cast<const unsigned char*>(data);
    for (std::size_t i = 0; i < size; ++i) {
      hash_ ^= p[i];
      hash_ *= 0x100000001b3ULL;
    }
  }
  template <typename T>
  void value(const T& v) {
    bytes(&v, sizeof(T));
  }
  std::uint64_t digest() const { return hash_; }

 private:
  std::uint64_t hash_ = 0xcbf29ce484222325ULL;
};

int threadCount(int requested) {
  if (requested > 0) return requested;
  return std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
}

// Runs body(k) for k in [lo, hi] on `threads` threads, each on a contiguous block of slabs.
void parallelSlabs(int lo, int hi, int threads, const std::function<void(int)>& body) {
  const int count = hi - lo + 1;
  if (count <= 0) return;
  threads = std::min(threads, count);
  if (threads <= 1) {
    for (int k = lo; k <= hi; ++k) body(k);
    return;
  }
  std::vector<std::thread> workers;
  for (int t = 0; t < threads; ++t) {
    const int begin = lo + count * t / threads;
    const int end = lo + count * (t + 1) / threads;
    workers.emplace_back([&body, begin, end] {
      for (int k = begin; k < end; ++k) body(k);
    });
  }
  for (std::thread& worker : workers) worker.join();
}

double boxDistance(const Eigen::AlignedBox3d& box, const Eigen::Vector3d& p,
                   Eigen::Vector3d* gradient) {
  const Eigen::Vector3d clamped = p.cwiseMax(box.min()).cwiseMin(box.max());
  const Eigen::Vector3d delta = p - clamped;
  const double d = delta.norm();
  if (gradient != nullptr) {
    *gradient = d > 0.0 ? Eigen::Vector3d(delta / d) : Eigen::Vector3d::Zero();
  }
  return d;
}

}  // namespace

struct DistanceField::ObjectRecord {
  std::string id;
  TriangleTree tree;
  Eigen::AlignedBox3d bounds;
  IndexBox mask_box;                 // nodes within two cells of the bounds
  std::vector<std::uint8_t> inside;  // over mask_box: 1 inside the object

  bool insideAt(int i, int j, int k) const {
    return mask_box.contains(i, j, k) && inside[mask_box.local(i, j, k)] != 0;
  }
};

// The computations shared by build, incremental add, removal and load.
class FieldBuilder {
 public:
  explicit FieldBuilder(DistanceField& field)
      : field_(field), h_(field.options_.cell_m), cap_(field.options_.max_distance_m) {}

  Eigen::Vector3d nodePosition(int i, int j, int k) const {
    return field_.origin_ + h_ * Eigen::Vector3d(i, j, k);
  }

  IndexBox nodesNear(const Eigen::AlignedBox3d& box, double grow) const {
    IndexBox out;
    const Eigen::Vector3d lo = (box.min().array() - grow - field_.origin_.array()) / h_;
    const Eigen::Vector3d hi = (box.max().array() + grow - field_.origin_.array()) / h_;
    for (int a = 0; a < 3; ++a) {
      out.lo[a] = std::max(0, static_cast<int>(std::ceil(lo[a])));
      out.hi[a] = std::min(field_.dims_[a] - 1, static_cast<int>(std::floor(hi[a])));
    }
    return out;
  }

  // Adds one object: distances over its band, its inside mask, the union by minimum.
  std::shared_ptr<const DistanceField::ObjectRecord> add(FieldObject object) {
    auto record = std::make_shared<DistanceField::ObjectRecord>(DistanceField::ObjectRecord{
        std::move(object.id), TriangleTree(std::move(object.mesh)), {}, {}, {}});
    record->bounds = record->tree.bounds();
    record->mask_box = nodesNear(record->bounds, 2.0 * h_);
    const IndexBox band = nodesNear(record->bounds, bandGrowth());
    if (band.empty()) return record;  // entirely outside the grid: only the outside bound sees it

    // Unsigned distances over the band, exact below the cap. Inside the mask box every value is
    // needed exactly (the node may turn out to be inside); outside it the node is outside the
    // object, so only values below the current field value can matter.
    std::vector<float> unsigned_distance(band.count(), static_cast<float>(cap_));
    parallelSlabs(band.lo.z(), band.hi.z(), threadCount(field_.options_.threads), [&](int k) {
      for (int j = band.lo.y(); j <= band.hi.y(); ++j) {
        for (int i = band.lo.x(); i <= band.hi.x(); ++i) {
          const Eigen::Vector3d p = nodePosition(i, j, k);
          double bound = cap_;
          if (!record->mask_box.contains(i, j, k)) {
            const double current = field_.values_[field_.index(i, j, k)];
            if (current <= 0.0) continue;
            bound = std::min(bound, current);
          }
          if (record->bounds.squaredExteriorDistance(p) >= bound * bound) continue;
          unsigned_distance[band.local(i, j, k)] =
              static_cast<float>(record->tree.distance(p, bound));
        }
      }
    });

    computeInsideMask(*record, band, unsigned_distance);

    for (int k = band.lo.z(); k <= band.hi.z(); ++k) {
      for (int j = band.lo.y(); j <= band.hi.y(); ++j) {
        for (int i = band.lo.x(); i <= band.hi.x(); ++i) {
          const float u = unsigned_distance[band.local(i, j, k)];
          const float signed_value = record->insideAt(i, j, k) ? -u : u;
          float& value = field_.values_[field_.index(i, j, k)];
          value = std::min(value, signed_value);
        }
      }
    }
    return record;
  }

  // Re-applies an existing object (with its stored mask) to the nodes of `region` only.
  void reapply(const DistanceField::ObjectRecord& record, const IndexBox& region) {
    const IndexBox box = nodesNear(record.bounds, bandGrowth()).intersection(region);
    if (box.empty()) return;
    parallelSlabs(box.lo.z(), box.hi.z(), threadCount(field_.options_.threads), [&](int k) {
      for (int j = box.lo.y(); j <= box.hi.y(); ++j) {
        for (int i = box.lo.x(); i <= box.hi.x(); ++i) {
          const Eigen::Vector3d p = nodePosition(i, j, k);
          if (record.bounds.squaredExteriorDistance(p) >= cap_ * cap_) continue;
          const float u = static_cast<float>(record.tree.distance(p, cap_));
          const float signed_value = record.insideAt(i, j, k) ? -u : u;
          float& value = field_.values_[field_.index(i, j, k)];
          value = std::min(value, signed_value);
        }
      }
    });
  }

  IndexBox band(const DistanceField::ObjectRecord& record) const {
    return nodesNear(record.bounds, bandGrowth());
  }

  // The band covers the truncation distance and always the inside mask's two cells.
  double bandGrowth() const { return std::max(cap_, 2.0 * h_); }

 private:
  // Winding number at nodes within 1.5 cells of the surface, flood fill elsewhere (see header).
  void computeInsideMask(DistanceField::ObjectRecord& record, const IndexBox& band,
                         const std::vector<float>& unsigned_distance) {
    const IndexBox& box = record.mask_box;
    constexpr std::uint8_t kUnknown = 0, kInside = 1, kOutside = 2;
    std::vector<std::uint8_t> state(box.count(), kUnknown);
    if (box.empty()) {
      record.inside.clear();
      return;
    }
    // A node farther than 1.5 cells from the surface has neighbours at least half a cell from
    // it, where the winding number is unambiguous, so copying their side is exact.
    const double near_limit = 1.5 * h_;
    auto near = [&](int i, int j, int k) {
      return unsigned_distance[band.local(i, j, k)] <= near_limit;
    };
    parallelSlabs(box.lo.z(), box.hi.z(), threadCount(field_.options_.threads), [&](int k) {
      for (int j = box.lo.y(); j <= box.hi.y(); ++j) {
        for (int i = box.lo.x(); i <= box.hi.x(); ++i) {
          if (!near(i, j, k)) continue;
          const double winding = record.tree.windingNumber(nodePosition(i, j, k));
          state[box.local(i, j, k)] = winding >= 0.5 ? kInside : kOutside;
        }
      }
    });
    std::deque<Eigen::Vector3i> queue;
    for (int k = box.lo.z(); k <= box.hi.z(); ++k) {
      for (int j = box.lo.y(); j <= box.hi.y(); ++j) {
        for (int i = box.lo.x(); i <= box.hi.x(); ++i) {
          if (state[box.local(i, j, k)] != kUnknown) queue.emplace_back(i, j, k);
        }
      }
    }
    static const int kSteps[6][3] = {{1, 0, 0},  {-1, 0, 0}, {0, 1, 0},
                                     {0, -1, 0}, {0, 0, 1},  {0, 0, -1}};
    auto flood = [&]() {
      while (!queue.empty()) {
        const Eigen::Vector3i n = queue.front();
        queue.pop_front();
        const std::uint8_t sign = state[box.local(n.x(), n.y(), n.z())];
        for (const auto& step : kSteps) {
          const Eigen::Vector3i m = n + Eigen::Vector3i(step[0], step[1], step[2]);
          if (!box.contains(m.x(), m.y(), m.z())) continue;
          std::uint8_t& other = state[box.local(m.x(), m.y(), m.z())];
          if (other != kUnknown) continue;
          other = sign;  // m is farther than 1.5 cells from the surface: same side as n
          queue.push_back(m);
        }
      }
    };
    flood();
    // Components the fill did not reach have no surface near them (e.g. a grid region deep
    // inside a large object): one winding number decides each.
    for (int k = box.lo.z(); k <= box.hi.z(); ++k) {
      for (int j = box.lo.y(); j <= box.hi.y(); ++j) {
        for (int i = box.lo.x(); i <= box.hi.x(); ++i) {
          std::uint8_t& seed = state[box.local(i, j, k)];
          if (seed != kUnknown) continue;
          seed = record.tree.windingNumber(nodePosition(i, j, k)) >= 0.5 ? kInside : kOutside;
          queue.emplace_back(i, j, k);
          flood();
        }
      }
    }
    record.inside.resize(box.count());
    for (std::size_t n = 0; n < state.size(); ++n) record.inside[n] = state[n] == kInside;
  }

  DistanceField& field_;
  double h_;
  double cap_;
};

namespace {

void checkObject(const FieldObject& object) {
  if (object.mesh.empty()) throw FieldError("field: object '" + object.id + "' has no triangles");
  const int count = static_cast<int>(object.mesh.vertices.size());
  for (const auto& t : object.mesh.triangles) {
    for (int v : t) {
      if (v < 0 || v >= count || !object.mesh.vertices[v].allFinite()) {
        throw FieldError("field: object '" + object.id + "' is not a valid mesh");
      }
    }
  }
  try {
    checkWithinWorld(object.mesh, object.id);
  } catch (const MeshError& e) {
    throw FieldError(std::string("field: ") + e.what());
  }
}

void checkOptions(const FieldOptions& options) {
  auto positive = [](double v) { return std::isfinite(v) && v > 0.0; };
  if (!positive(options.cell_m))
    throw FieldError("field: cell_m must be positive and finite, got " +
                     std::to_string(options.cell_m));
  if (!positive(options.max_distance_m)) {
    throw FieldError("field: max_distance_m must be positive and finite, got " +
                     std::to_string(options.max_distance_m));
  }
  if (!std::isfinite(options.margin_m) || options.margin_m < 0.0) {
    throw FieldError("field: margin_m must be finite and >= 0");
  }
  if (options.region && (!options.region->min().allFinite() || !options.region->max().allFinite() ||
                         options.region->isEmpty())) {
    throw FieldError("field: region must be finite with min < max");
  }
  for (const Plane& plane : options.planes) {
    if (!plane.normal.allFinite() || std::abs(plane.normal.norm() - 1.0) > 1e-9 ||
        !std::isfinite(plane.offset)) {
      throw FieldError("field: plane normals must be unit vectors with a finite offset");
    }
  }
}

}  // namespace

Eigen::AlignedBox3d DistanceField::automaticRegion(const Eigen::AlignedBox3d& object_bounds,
                                                   const FieldOptions& options) {
  if (object_bounds.isEmpty()) throw FieldError("field: no objects and no region given");
  Eigen::AlignedBox3d region = object_bounds;
  region.min().array() -= options.margin_m;
  region.max().array() += options.margin_m;
  // Nothing lies below the floor: keep one cell under it.
  for (const Plane& plane : options.planes) {
    if (plane.normal == Eigen::Vector3d::UnitZ()) {
      region.min().z() = std::max(region.min().z(), plane.offset - options.cell_m);
    }
  }
  if (region.isEmpty()) throw FieldError("field: the objects lie below the floor");
  return region;
}

DistanceField DistanceField::emptyGrid(const std::vector<FieldObject>& objects,
                                       const FieldOptions& options) {
  checkOptions(options);
  std::map<std::string, int> ids;
  for (const FieldObject& object : objects) {
    checkObject(object);
    if (!ids.emplace(object.id, 0).second) {
      throw FieldError("field: object id '" + object.id + "' appears twice");
    }
  }

  Eigen::AlignedBox3d region;
  if (options.region) {
    region = *options.region;
  } else {
    Eigen::AlignedBox3d object_bounds;
    for (const FieldObject& object : objects) object_bounds.extend(bounds(object.mesh));
    region = automaticRegion(object_bounds, options);
  }

  DistanceField field;
  field.options_ = options;
  field.options_.region = region;  // the resolved region, part of the content
  const double h = options.cell_m;
  field.origin_ = (region.min() / h).array().floor() * h;
  double total = 1.0;  // in double first: the product of three axes can overflow size_t
  for (int a = 0; a < 3; ++a) {
    total *= std::max(2.0, std::ceil((region.max()[a] - field.origin_[a]) / h - 1e-9) + 1.0);
  }
  if (!(total <= static_cast<double>(options.max_nodes))) {
    constexpr double kMiB = 1024.0 * 1024.0;
    std::ostringstream message;
    message << std::setprecision(3) << "field: the region needs " << total << " nodes ("
            << total * sizeof(float) / kMiB << " MiB), more than the limit of "
            << static_cast<double>(options.max_nodes) << " ("
            << static_cast<double>(options.max_nodes) * sizeof(float) / kMiB
            << " MiB); use a larger cell_m or a smaller region";
    throw FieldError(message.str());
  }
  std::size_t count = 1;
  for (int a = 0; a < 3; ++a) {
    const double cells = std::ceil((region.max()[a] - field.origin_[a]) / h - 1e-9);
    field.dims_[a] = std::max(2, static_cast<int>(cells) + 1);
    count *= static_cast<std::size_t>(field.dims_[a]);
  }
  field.values_.assign(count, static_cast<float>(options.max_distance_m));
  return field;
}

DistanceField DistanceField::build(std::vector<FieldObject> objects, const FieldOptions& options) {
  DistanceField field = emptyGrid(objects, options);
  FieldBuilder builder(field);
  for (FieldObject& object : objects) field.objects_.push_back(builder.add(std::move(object)));
  field.updateHash();
  return field;
}

DistanceField DistanceField::withObject(FieldObject object) const {
  for (const auto& record : objects_) {
    if (record->id == object.id) throw FieldError("field: object id '" + object.id + "' exists");
  }
  checkObject(object);
  DistanceField next = *this;
  FieldBuilder builder(next);
  next.objects_.push_back(builder.add(std::move(object)));
  next.updateHash();
  return next;
}

DistanceField DistanceField::withoutObject(std::string_view id) const {
  auto it = std::find_if(objects_.begin(), objects_.end(),
                         [&](const auto& record) { return record->id == id; });
  if (it == objects_.end()) {
    throw FieldError("field: no object '" + std::string(id) + "'");
  }
  DistanceField next = *this;
  next.objects_.erase(next.objects_.begin() + (it - objects_.begin()));
  FieldBuilder builder(next);
  const IndexBox affected = builder.band(**it);
  const auto cap = static_cast<float>(options_.max_distance_m);
  for (int k = affected.lo.z(); k <= affected.hi.z(); ++k) {
    for (int j = affected.lo.y(); j <= affected.hi.y(); ++j) {
      for (int i = affected.lo.x(); i <= affected.hi.x(); ++i) next.values_[index(i, j, k)] = cap;
    }
  }
  for (const auto& record : next.objects_) builder.reapply(*record, affected);
  next.updateHash();
  return next;
}

double DistanceField::freeRadius(const Eigen::Vector3d& p, double level) const {
  const double d = distance(p);
  if (!(d > level)) return 0.0;
  constexpr double kSpare = 1e-9;  // the grid's faces, against rounding
  const Eigen::AlignedBox3d grid = gridBox();
  const double bound = interpolationBound();
  if (grid.contains(p)) {
    // Within the grid: sqrt(3)-Lipschitz, or within 2 bounds of the 1-Lipschitz truth.
    const double within = std::max((d - level) / 1.7320508075688772, d - 2.0 * bound - level);
    const double edge =
        std::max(0.0, std::min((p - grid.min()).minCoeff(), (grid.max() - p).minCoeff()) - kSpare);
    if (within <= edge) return within;
    // Across the edge: the boxes and planes, 1-Lipschitz, from p.
    return std::min(within, std::max(edge, outsideDistance(p) - level));
  }
  // Outside: 1-Lipschitz; into the grid the interpolation is at most a bound below the truth,
  // which is at least the (truncated) value here.
  const double without = d - level;
  const double edge = std::max(0.0, grid.exteriorDistance(p) - kSpare);
  if (without <= edge) return without;
  return std::min(without, std::max(edge, std::min(d, options_.max_distance_m) - bound - level));
}

double DistanceField::outsideDistance(const Eigen::Vector3d& p, Eigen::Vector3d* gradient) const {
  double best = std::numeric_limits<double>::infinity();
  Eigen::Vector3d g = Eigen::Vector3d::Zero();
  for (const auto& record : objects_) {
    const double d = boxDistance(record->bounds, p, gradient != nullptr ? &g : nullptr);
    if (d < best) {
      best = d;
      if (gradient != nullptr) *gradient = g;
    }
  }
  for (const Plane& plane : options_.planes) {
    const double d = plane.normal.dot(p) - plane.offset;
    if (d < best) {
      best = d;
      if (gradient != nullptr) *gradient = plane.normal;
    }
  }
  if (!std::isfinite(best)) {  // no objects, no planes: nothing is near
    if (gradient != nullptr) gradient->setZero();
    return options_.max_distance_m;
  }
  return best;
}

double DistanceField::distance(const Eigen::Vector3d& p, Eigen::Vector3d* gradient) const {
  if (!p.allFinite()) {  // fail closed: a NaN position is never free space
    if (gradient != nullptr) gradient->setZero();
    return -std::numeric_limits<double>::infinity();
  }
  double best = std::numeric_limits<double>::infinity();
  const Eigen::Vector3d f = (p - origin_) / options_.cell_m;
  const bool in_grid =
      (f.array() >= 0.0).all() && (f.array() <= (dims_.array() - 1).cast<double>()).all();
  if (in_grid) {
    int i = std::min(static_cast<int>(f.x()), dims_.x() - 2);
    int j = std::min(static_cast<int>(f.y()), dims_.y() - 2);
    int k = std::min(static_cast<int>(f.z()), dims_.z() - 2);
    const double tx = f.x() - i;
    const double ty = f.y() - j;
    const double tz = f.z() - k;
    const std::size_t sx = 1;
    const auto sy = static_cast<std::size_t>(dims_.x());
    const std::size_t sz = sy * static_cast<std::size_t>(dims_.y());
    const float* v = values_.data() + index(i, j, k);
    const double v000 = v[0], v100 = v[sx], v010 = v[sy], v110 = v[sx + sy];
    const double v001 = v[sz], v101 = v[sx + sz], v011 = v[sy + sz], v111 = v[sx + sy + sz];
    // Interpolate along x, then y, then z; the gradient differentiates the same expression.
    const double c00 = v000 + tx * (v100 - v000);
    const double c10 = v010 + tx * (v110 - v010);
    const double c01 = v001 + tx * (v101 - v001);
    const double c11 = v011 + tx * (v111 - v011);
    const double c0 = c00 + ty * (c10 - c00);
    const double c1 = c01 + ty * (c11 - c01);
    best = c0 + tz * (c1 - c0);
    if (gradient != nullptr) {
      const double inv_h = 1.0 / options_.cell_m;
      const double dx0 = (1 - ty) * (v100 - v000) + ty * (v110 - v010);
      const double dx1 = (1 - ty) * (v101 - v001) + ty * (v111 - v011);
      gradient->x() = ((1 - tz) * dx0 + tz * dx1) * inv_h;
      gradient->y() = ((1 - tz) * (c10 - c00) + tz * (c11 - c01)) * inv_h;
      gradient->z() = (c1 - c0) * inv_h;
    }
  } else {
    // Outside the grid: the distance to the nearest object bounding box (a lower bound), and the
    // planes.
    return outsideDistance(p, gradient);
  }
  for (const Plane& plane : options_.planes) {
    const double d = plane.normal.dot(p) - plane.offset;
    if (d < best) {
      best = d;
      if (gradient != nullptr) *gradient = plane.normal;
    }
  }
  return best;
}

Eigen::AlignedBox3d DistanceField::gridBox() const {
  return {origin_, origin_ + options_.cell_m * (dims_.array() - 1).cast<double>().matrix()};
}

std::vector<std::string> DistanceField::objectIds() const {
  std::vector<std::string> ids;
  for (const auto& record : objects_) ids.push_back(record->id);
  return ids;
}

std::string DistanceField::nearestObject(const Eigen::Vector3d& p, bool* inside) const {
  if (inside != nullptr) *inside = false;
  // An object that holds p is the one meant, however far its surface (a large enclosure).
  for (const auto& record : objects_) {
    if (record->bounds.contains(p) && record->tree.windingNumber(p) >= 0.5) {
      if (inside != nullptr) *inside = true;
      return record->id;
    }
  }
  std::string nearest;
  double best = std::numeric_limits<double>::infinity();
  for (const auto& record : objects_) {
    const double d = record->tree.distance(p, best);
    if (d < best) {
      best = d;
      nearest = record->id;
    }
  }
  for (const Plane& plane : options_.planes) {
    const double d = std::abs(plane.normal.dot(p) - plane.offset);
    if (d < best) {
      best = d;
      nearest = plane.normal == Plane::floor().normal && plane.offset == 0.0 ? "floor" : "plane";
    }
  }
  return nearest;
}

void DistanceField::updateHash() {
  Fnv1a h;
  constexpr std::uint32_t kFormat = 1;
  h.value(kFormat);
  h.value(options_.cell_m);
  h.value(options_.max_distance_m);
  h.value(origin_);
  h.value(dims_);
  std::vector<const ObjectRecord*> sorted;
  for (const auto& record : objects_) sorted.push_back(record.get());
  std::sort(sorted.begin(), sorted.end(),
            [](const ObjectRecord* a, const ObjectRecord* b) { return a->id < b->id; });
  for (const ObjectRecord* record : sorted) {
    h.value(record->id.size());
    h.bytes(record->id.data(), record->id.size());
    const TriangleMesh& mesh = record->tree.mesh();
    h.value(mesh.vertices.size());
    for (const Eigen::Vector3d& v : mesh.vertices) h.value(v);
    h.value(mesh.triangles.size());
    h.bytes(mesh.triangles.data(), mesh.triangles.size() * sizeof(mesh.triangles[0]));
  }
  hash_ = h.digest();
}

namespace {

// Version 2: the word-wise checksum below (version 1 files are rebuilt).
constexpr char kMagic[8] = {'C', 'A', 'S', 'T', 'S', 'D', 'F', '2'};

// The integrity check of a field file (corruption, not tampering): four independent
// multiply-xorshift lanes over 8-byte words, so that tens of megabytes of nodes cost
// milliseconds rather than the tens a byte-wise hash takes.
class WordChecksum {
 public:
  void bytes(const void* data, std::size_t size) {
    const auto* p = static_cast<const unsigned char*>(data);
    std::size_t i = 0;
    for (; i + 32 <= size; i += 32) {
      for (std::size_t k = 0; k < 4; ++k) {
        std::uint64_t word;
        std::memcpy(&word, p + i + 8 * k, sizeof word);
        lanes_[k] = mix(lanes_[k] ^ word);
      }
    }
    for (; i < size; ++i) lanes_[0] = mix(lanes_[0] ^ p[i]);
    length_ += size;
  }
  std::uint64_t digest() const {
    std::uint64_t h = length_;
    for (std::uint64_t lane : lanes_) h = mix(h ^ lane);
    return h;
  }

 private:
  static std::uint64_t mix(std::uint64_t x) {
    x *= 0x9e3779b97f4a7c15ULL;
    return x ^ (x >> 29);
  }
  std::uint64_t lanes_[4] = {1, 2, 3, 4};
  std::uint64_t length_ = 0;
};

std::uint64_t valuesChecksum(
    const std::vector<float>& values,
    const std::vector<std::shared_ptr<const DistanceField::ObjectRecord>>& objects) {
  WordChecksum h;
  h.bytes(values.data(), values.size() * sizeof(float));
  for (const auto& record : objects) h.bytes(record->inside.data(), record->inside.size());
  return h.digest();
}

template <typename T>
void put(std::ostream& out, const T& value) {
  out.write(reinterpret_cast<const char*>(&value), sizeof(T));
}

template <typename T>
T get(std::istream& in, const std::string& file) {
  T value;
  if (!in.read(reinterpret_cast<char*>(&value), sizeof(T))) {
    throw FieldError("field file '" + file + "': truncated");
  }
  return value;
}

}  // namespace

void DistanceField::save(const std::filesystem::path& file) const {
  // A unique temporary name: concurrent saves of one field never interleave.
  static std::atomic<unsigned> counter{0};
  const std::filesystem::path temp =
      file.string() + ".tmp." + std::to_string(::getpid()) + "." + std::to_string(counter++);
  std::error_code ec;
  // Whatever fails below (a full disk), no partial temporary stays behind.
  struct RemoveUnlessRenamed {
    const std::filesystem::path& path;
    bool renamed = false;
    ~RemoveUnlessRenamed() {
      std::error_code ignored;
      if (!renamed) std::filesystem::remove(path, ignored);
    }
  } cleanup{temp};
  {
    std::ofstream out(temp, std::ios::binary | std::ios::trunc);
    if (!out) throw FieldError("field file '" + file.string() + "': cannot write");
    out.write(kMagic, sizeof(kMagic));
    put(out, hash_);
    put(out, dims_);
    put(out, static_cast<std::uint64_t>(values_.size()));
    out.write(reinterpret_cast<const char*>(values_.data()),
              static_cast<std::streamsize>(values_.size() * sizeof(float)));
    put(out, static_cast<std::uint64_t>(objects_.size()));
    for (const auto& record : objects_) {
      put(out, static_cast<std::uint64_t>(record->id.size()));
      out.write(record->id.data(), static_cast<std::streamsize>(record->id.size()));
      put(out, static_cast<std::uint64_t>(record->inside.size()));
      out.write(reinterpret_cast<const char*>(record->inside.data()),
                static_cast<std::streamsize>(record->inside.size()));
    }
    put(out, valuesChecksum(values_, objects_));
    out.write(kMagic, sizeof(kMagic));  // trailer: a complete file ends with it
    out.flush();
    if (!out) throw FieldError("field file '" + file.string() + "': write failed (disk full?)");
  }
  std::filesystem::rename(temp, file, ec);
  if (ec) throw FieldError("field file '" + file.string() + "': cannot rename into place");
  cleanup.renamed = true;
}

DistanceField DistanceField::load(const std::filesystem::path& file,
                                  std::vector<FieldObject> objects, const FieldOptions& options) {
  const std::string name = file.string();
  std::ifstream in(file, std::ios::binary);
  if (!in) throw FieldError("field file '" + name + "': cannot open");
  // Grid geometry and options are resolved exactly as build() does; only the values are read.
  char magic[8];
  if (!in.read(magic, sizeof(magic)) || std::memcmp(magic, kMagic, sizeof(magic)) != 0) {
    throw FieldError("field file '" + name + "': not a CAST field file");
  }
  const auto hash = get<std::uint64_t>(in, name);

  DistanceField field = emptyGrid(objects, options);
  const auto dims = get<Eigen::Vector3i>(in, name);
  const auto count = get<std::uint64_t>(in, name);
  if (dims != field.dims_ || count != field.values_.size()) {
    throw FieldError("field file '" + name + "': grid does not match the scene");
  }
  if (!in.read(reinterpret_cast<char*>(field.values_.data()),
               static_cast<std::streamsize>(count * sizeof(float)))) {
    throw FieldError("field file '" + name + "': truncated");
  }
  const auto object_count = get<std::uint64_t>(in, name);
  if (object_count != objects.size()) {
    throw FieldError("field file '" + name + "': saved for other objects");
  }
  FieldBuilder builder(field);
  for (FieldObject& object : objects) {
    const auto id_size = get<std::uint64_t>(in, name);
    if (id_size != object.id.size()) {
      throw FieldError("field file '" + name + "': saved for other objects");
    }
    std::string id(id_size, '\0');
    if (!in.read(id.data(), static_cast<std::streamsize>(id_size)) || id != object.id) {
      throw FieldError("field file '" + name + "': saved for other objects");
    }
    auto record = std::make_shared<ObjectRecord>(
        ObjectRecord{std::move(object.id), TriangleTree(std::move(object.mesh)), {}, {}, {}});
    record->bounds = record->tree.bounds();
    record->mask_box = builder.nodesNear(record->bounds, 2.0 * field.options_.cell_m);
    const auto mask_size = get<std::uint64_t>(in, name);
    if (mask_size != record->mask_box.count()) {
      throw FieldError("field file '" + name + "': saved for other objects");
    }
    record->inside.resize(mask_size);
    if (!in.read(reinterpret_cast<char*>(record->inside.data()),
                 static_cast<std::streamsize>(mask_size))) {
      throw FieldError("field file '" + name + "': truncated");
    }
    field.objects_.push_back(std::move(record));
  }
  const auto checksum = get<std::uint64_t>(in, name);
  if (!in.read(magic, sizeof(magic)) || std::memcmp(magic, kMagic, sizeof(magic)) != 0) {
    throw FieldError("field file '" + name + "': truncated");
  }
  if (checksum != valuesChecksum(field.values_, field.objects_)) {
    throw FieldError("field file '" + name + "': corrupt (checksum mismatch)");
  }
  for (float v : field.values_) {
    if (!std::isfinite(v)) throw FieldError("field file '" + name + "': corrupt (non-finite)");
  }
  field.updateHash();
  if (field.hash_ != hash) {
    throw FieldError("field file '" + name + "': content hash does not match the scene");
  }
  return field;
}

}  // namespace cast::geometry
