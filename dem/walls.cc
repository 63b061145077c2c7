#include "dem/walls.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "dem/binary_io.h"
#include "dem/errors.h"

namespace dem {


// Contacts of one wall with particles, gathered so that the contact law runs as one loop
// over all of them (branch-free, vectorised by the compiler); the forces are then applied
// in the order the contacts were gathered.
struct WallContactBatch {
  static constexpr std::size_t kSize = 64;
  std::size_t size = 0;
  std::uint32_t particle[kSize];
  std::uint32_t triangle[kSize];  // mesh walls: the triangle in contact
  double* hist[kSize];
  double nx[kSize], ny[kSize], nz[kSize];  // unit normal, wall to particle
  double overlap[kSize], r[kSize], m[kSize];
  double vx[kSize], vy[kSize], vz[kSize], wx[kSize], wy[kSize], wz[kSize];
  double ux[kSize], uy[kSize], uz[kSize];  // wall velocity at the contact point
  double cx[kSize], cy[kSize], cz[kSize];  // contact point
  double bx[kSize], by[kSize], bz[kSize];  // barycentric weights of the contact point (mesh)
  double e_star[kSize], g_star[kSize], damping[kSize], friction[kSize];
  double sx[kSize], sy[kSize], sz[kSize];  // tangential history (in/out)
  double fn[kSize], ftx[kSize], fty[kSize], ftz[kSize], kn[kSize], gamma_n[kSize];

  bool full() const { return size == kSize; }

  void push(const ForceContext& ctx, int wall_material, std::size_t i, double delta,
            const Vec3& n, const Vec3& c, const Vec3& wall_velocity, double* h,
            std::uint32_t tri = 0, const Vec3& bary = {}) {
    const ParticleData& p = ctx.particles;
    const std::size_t k = size++;
    particle[k] = static_cast<std::uint32_t>(i);
    triangle[k] = tri;
    hist[k] = h;
    nx[k] = n.x; ny[k] = n.y; nz[k] = n.z;
    overlap[k] = delta;
    r[k] = p.radius[i]; m[k] = p.mass[i];
    vx[k] = p.vx[i]; vy[k] = p.vy[i]; vz[k] = p.vz[i];
    wx[k] = p.wx[i]; wy[k] = p.wy[i]; wz[k] = p.wz[i];
    ux[k] = wall_velocity.x; uy[k] = wall_velocity.y; uz[k] = wall_velocity.z;
    cx[k] = c.x; cy[k] = c.y; cz[k] = c.z;
    bx[k] = bary.x; by[k] = bary.y; bz[k] = bary.z;
    const PairCoefficients& pc = ctx.materials.pair(p.material[i], wall_material);
    e_star[k] = pc.e_star; g_star[k] = pc.g_star; damping[k] = pc.damping; friction[k] = pc.friction;
    sx[k] = h[0]; sy[k] = h[1]; sz[k] = h[2];
  }

  // The contact law over the batch. Wall: R_j, m_j -> infinity, so R* = r_i and m* = m_i.
  template <typename Law>
  void evaluate(const Law& law, double dt) {
    for (std::size_t k = 0; k < size; ++k) {
      const double ri = r[k];
      const double ax = nx[k] * (-ri), ay = ny[k] * (-ri), az = nz[k] * (-ri);  // centre to contact
      // Surface velocity relative to the wall: v + w x arm - u
      const double rvx = (vx[k] + (wy[k] * az - wz[k] * ay)) - ux[k];
      const double rvy = (vy[k] + (wz[k] * ax - wx[k] * az)) - uy[k];
      const double rvz = (vz[k] + (wx[k] * ay - wy[k] * ax)) - uz[k];
      double s0 = sx[k], s1 = sy[k], s2 = sz[k];
      law(e_star[k], g_star[k], damping[k], friction[k], ri, m[k], overlap[k], nx[k], ny[k],
          nz[k], rvx, rvy, rvz, dt, s0, s1, s2, fn[k], ftx[k], fty[k], ftz[k], kn[k], gamma_n[k]);
      sx[k] = s0; sy[k] = s1; sz[k] = s2;
    }
  }

  // Evaluates the law, applies force and torque to the particles in order, and calls
  // on_contact(k, force on the particle) for the wall's share; empties the batch.
  template <typename Law, typename OnContact>
  void flush(ForceContext& ctx, const Law& law, int wall_material, OnContact&& on_contact) {
    evaluate(law, ctx.dt);
    ParticleData& p = ctx.particles;
    for (std::size_t k = 0; k < size; ++k) {
      const std::uint32_t i = particle[k];
      double* h = hist[k];
      h[0] = sx[k]; h[1] = sy[k]; h[2] = sz[k];
      const Vec3 n{nx[k], ny[k], nz[k]};
      const Vec3 fnv = n * fn[k];
      const Vec3 ft{ftx[k], fty[k], ftz[k]};
      const Vec3 ftot = fnv + ft;
      const Vec3 arm = n * (-r[k]);  // centre to contact point
      Vec3 torque = cross(arm, ft);
      if (ctx.options.rolling != RollingModel::none) {
        const PairCoefficients& pc = ctx.materials.pair(p.material[i], wall_material);
        if (pc.rolling_friction > 0.0)
          torque += rolling_torque(ctx.options.rolling, pc.rolling_friction, r[k], kn[k],
                                   norm(fnv), n, Vec3{wx[k], wy[k], wz[k]}, ctx.dt, h + 3);
      }
      p.fx[i] += ftot.x; p.fy[i] += ftot.y; p.fz[i] += ftot.z;
      p.tx[i] += torque.x; p.ty[i] += torque.y; p.tz[i] += torque.z;
      if (ctx.records)
        ctx.records->push_back({p.position(i), Vec3{cx[k], cy[k], cz[k]}, fnv, ft, ctx.wall_index});
      ++ctx.n_contacts;
      on_contact(k, ftot);
    }
    size = 0;
  }
};

namespace {

inline bool nonzero(const double* h, int n) {
  for (int k = 0; k < n; ++k)
    if (h[k] != 0.0) return true;
  return false;
}

}  // namespace

// ---------------------------------------------------------------------------------------
void PrimitiveWall::rebuild(const ParticleData& p, double skin, int history_size,
                            const std::vector<std::uint32_t>* new_to_old) {
  const std::size_t n = p.n_owned();
  if (new_to_old && history_.size() == n * hsize_ && hsize_ == history_size) {
    std::vector<double> h(n * hsize_);
    for (std::size_t k = 0; k < n; ++k)
      for (int c = 0; c < hsize_; ++c) h[k * hsize_ + c] = history_[(*new_to_old)[k] * hsize_ + c];
    history_ = std::move(h);
  } else if (history_.size() != n * history_size) {
    hsize_ = history_size;
    history_.assign(n * hsize_, 0.0);
  }
  // Between rebuilds particles move less than skin/2 minus the wall's motion, so a particle
  // whose surface is farther than the skin cannot touch the wall before the next rebuild.
  near_.clear();
  for (std::size_t i = 0; i < n; ++i) {  // owned range
    if (surface_distance(p.position(i)) < p.radius[i] + skin)
      near_.push_back(static_cast<std::uint32_t>(i));
    else
      clear_history(i);
  }
  moved_ = 0.0;
}

template <typename Law>
void PrimitiveWall::queue_contact(ForceContext& ctx, const Law& law, WallContactBatch& batch,
                                  std::size_t i, double overlap, const Vec3& n, const Vec3& c,
                                  const Vec3& wall_velocity) {
  batch.push(ctx, material(), i, overlap, n, c, wall_velocity, &history_[i * hsize_]);
  if (batch.full()) flush_contacts(ctx, law, batch);
}

template <typename Law>
void PrimitiveWall::flush_contacts(ForceContext& ctx, const Law& law, WallContactBatch& batch) {
  batch.flush(ctx, law, material(), [&](std::size_t k, const Vec3& f) {
    add_load(Vec3{batch.cx[k], batch.cy[k], batch.cz[k]}, -f, Law::kTangentStiffness * batch.kn[k],
             batch.gamma_n[k]);
  });
}

void PrimitiveWall::clear_history(std::size_t i) {
  double* h = &history_[i * hsize_];
  if (nonzero(h, hsize_))
    for (int k = 0; k < hsize_; ++k) h[k] = 0.0;
}

// ---------------------------------------------------------------------------------------
PlaneWall::PlaneWall(std::string name, int material, const Vec3& point, const Vec3& normal)
    : PrimitiveWall(std::move(name), material), point_(point) {
  const double l = norm(normal);
  if (!(l > 0.0)) throw InputError("plane wall '" + this->name() + "': normal must be non-zero");
  normal_ = normal / l;
}

void PlaneWall::translate(const Vec3& d) {
  point_ += d;
  moved_ += norm(d);
}

void PlaneWall::compute(ForceContext& ctx) {
  with_contact_law(ctx.options, [&](const auto& law) { compute_with(ctx, law); });
}

template <typename Law>
void PlaneWall::compute_with(ForceContext& ctx, const Law& law) {
  ParticleData& p = ctx.particles;
  WallContactBatch batch;
  for (const std::uint32_t i : near_) {  // owned particles within reach
    const double d = (p.x[i] - point_.x) * normal_.x + (p.y[i] - point_.y) * normal_.y +
                     (p.z[i] - point_.z) * normal_.z;
    const double r = p.radius[i];
    if (d >= r || p.fixed[i]) {
      clear_history(i);
      continue;
    }
    const Vec3 c = p.position(i) - normal_ * d;
    queue_contact(ctx, law, batch, i, r - d, normal_, c, velocity());
  }
  flush_contacts(ctx, law, batch);
}

// ---------------------------------------------------------------------------------------
CylinderWall::CylinderWall(std::string name, int material, double cx, double cy, double radius,
                           double z_min, double z_max)
    : PrimitiveWall(std::move(name), material),
      cx_(cx), cy_(cy), radius_(radius), z_min_(z_min), z_max_(z_max) {
  if (!(radius > 0.0))
    throw InputError("cylinder wall '" + this->name() + "': radius must be positive");
}

void CylinderWall::translate(const Vec3& d) {
  cx_ += d.x; cy_ += d.y; z_min_ += d.z; z_max_ += d.z;
  moved_ += norm(d);
}

double CylinderWall::surface_distance(const Vec3& x) const {
  // Radial distance only: a particle may enter the z range between rebuilds.
  return radius_ - std::hypot(x.x - cx_, x.y - cy_);
}

void CylinderWall::compute(ForceContext& ctx) {
  with_contact_law(ctx.options, [&](const auto& law) { compute_with(ctx, law); });
}

template <typename Law>
void CylinderWall::compute_with(ForceContext& ctx, const Law& law) {
  ParticleData& p = ctx.particles;
  WallContactBatch batch;
  for (const std::uint32_t i : near_) {  // owned particles within reach
    const double dx = p.x[i] - cx_, dy = p.y[i] - cy_;
    const double r = p.radius[i];
    const double rho2 = dx * dx + dy * dy;
    const double lim = radius_ - r;  // no contact while rho < R - r
    if ((lim > 0.0 && rho2 <= lim * lim) || p.fixed[i] || p.z[i] < z_min_ || p.z[i] > z_max_ ||
        rho2 == 0.0) {
      clear_history(i);
      continue;
    }
    const double rho = std::sqrt(rho2);
    const double gap = radius_ - rho;
    const Vec3 n{-dx / rho, -dy / rho, 0.0};  // from the wall towards the axis
    const Vec3 c{cx_ + dx / rho * radius_, cy_ + dy / rho * radius_, p.z[i]};
    queue_contact(ctx, law, batch, i, r - gap, n, c, velocity());
  }
  flush_contacts(ctx, law, batch);
}

// ---------------------------------------------------------------------------------------
Vec3 closest_point_on_triangle(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c,
                               int& region, Vec3& bary) {
  const Vec3 ab = b - a, ac = c - a, ap = p - a;
  const double d1 = dot(ab, ap), d2 = dot(ac, ap);
  if (d1 <= 0.0 && d2 <= 0.0) { region = 1; bary = {1, 0, 0}; return a; }
  const Vec3 bp = p - b;
  const double d3 = dot(ab, bp), d4 = dot(ac, bp);
  if (d3 >= 0.0 && d4 <= d3) { region = 2; bary = {0, 1, 0}; return b; }
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0) {
    const double v = d1 / (d1 - d3);
    region = 4; bary = {1 - v, v, 0};
    return a + ab * v;
  }
  const Vec3 cp = p - c;
  const double d5 = dot(ab, cp), d6 = dot(ac, cp);
  if (d6 >= 0.0 && d5 <= d6) { region = 3; bary = {0, 0, 1}; return c; }
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0) {
    const double w = d2 / (d2 - d6);
    region = 6; bary = {1 - w, 0, w};
    return a + ac * w;
  }
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0) {
    const double w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
    region = 5; bary = {0, 1 - w, w};
    return b + (c - b) * w;
  }
  const double denom = 1.0 / (va + vb + vc);
  const double v = vb * denom, w = vc * denom;
  region = 0; bary = {1 - v - w, v, w};
  return a + ab * v + ac * w;
}

namespace {
// Vertex indices of the feature of triangle t named by region (count 1 or 2; 0 for face).
int feature_vertices(const std::array<std::uint32_t, 3>& t, int region, std::uint32_t out[2]) {
  switch (region) {
    case 1: case 2: case 3: out[0] = t[region - 1]; return 1;
    case 4: out[0] = t[0]; out[1] = t[1]; return 2;
    case 5: out[0] = t[1]; out[1] = t[2]; return 2;
    case 6: out[0] = t[2]; out[1] = t[0]; return 2;
    default: return 0;
  }
}
// Region from barycentric weights, treating weights below tol as zero, so that a point on a
// shared edge is classified as on that edge whichever triangle reports it.
int region_from_bary(const Vec3& b, int region) {
  constexpr double kTol = 1e-9;
  const bool za = b.x <= kTol, zb = b.y <= kTol, zc = b.z <= kTol;
  const int zeros = za + zb + zc;
  if (zeros >= 2) return !za ? 1 : (!zb ? 2 : 3);
  if (zeros == 1) return za ? 5 : (zb ? 6 : 4);
  return region;
}
bool has_vertex(const std::array<std::uint32_t, 3>& t, std::uint32_t v) {
  return t[0] == v || t[1] == v || t[2] == v;
}
}  // namespace

MeshWall::MeshWall(std::string name, int material, TriangleMesh mesh)
    : Wall(std::move(name), material), mesh_(std::move(mesh)) {
  if (mesh_.n_triangles() == 0)
    throw InputError("mesh wall '" + this->name() + "': mesh has no triangles");
  tri_force_.assign(mesh_.n_triangles(), Vec3{});
}

void MeshWall::translate(const Vec3& d) {
  mesh_.translate(d);
  ++geometry_version_;
}

namespace {
void check_vertex_count(const char* who, std::size_t n_mesh, std::size_t n_positions, std::size_t n_velocities) {
  if (n_positions != n_mesh || n_velocities != n_mesh)
    throw std::invalid_argument(std::string("MeshWall::") + who + ": " + std::to_string(n_positions) + " positions and " +
                                std::to_string(n_velocities) + " velocities for a mesh of " + std::to_string(n_mesh) +
                                " vertices");
}
}  // namespace

void MeshWall::set_vertices(const std::vector<Vec3>& positions,
                            const std::vector<Vec3>& velocities) {
  check_vertex_count("set_vertices", mesh_.vertices.size(), positions.size(), velocities.size());
  mesh_.vertices = positions;
  vertex_velocity_ = velocities;
  ++geometry_version_;
}

void MeshWall::swap_vertices(std::vector<Vec3>& positions, std::vector<Vec3>& velocities) {
  check_vertex_count("swap_vertices", mesh_.vertices.size(), positions.size(), velocities.size());
  mesh_.vertices.swap(positions);
  vertex_velocity_.swap(velocities);
  ++geometry_version_;
}

void MeshWall::advance(double dt) {
  if (vertex_velocity_.empty()) {
    translate(velocity() * dt);
  } else {
    for (std::size_t v = 0; v < mesh_.vertices.size(); ++v) mesh_.vertices[v] += vertex_velocity_[v] * dt;
    ++geometry_version_;
  }
}

double MeshWall::displacement_since_rebuild() const {
  if (vertex_at_rebuild_.size() != mesh_.vertices.size()) return std::numeric_limits<double>::max();
  if (moved_version_ == geometry_version_) return moved_cache_;
  double m2 = 0.0;
  for (std::size_t v = 0; v < mesh_.vertices.size(); ++v)
    m2 = std::max(m2, norm2(mesh_.vertices[v] - vertex_at_rebuild_[v]));
  moved_cache_ = std::sqrt(m2);
  moved_version_ = geometry_version_;
  return moved_cache_;
}

std::size_t MeshWall::memory_bytes() const {
  return cand_offset_.capacity() * 4 + cand_tri_.capacity() * 4 + cand_hist_.capacity() * 8 +
         cand_active_.capacity() + mesh_.vertices.capacity() * 24 + mesh_.triangles.capacity() * 12 +
         tri_force_.capacity() * 24 + vertex_at_rebuild_.capacity() * 24 + near_.capacity() * 4 +
         near_ref_.capacity() * 24 + cand_d0_.capacity() * 4;
}

void MeshWall::reset_load() {
  Wall::reset_load();
  std::fill(tri_force_.begin(), tri_force_.end(), Vec3{});
  std::fill(vertex_force_.begin(), vertex_force_.end(), Vec3{});
}

void MeshWall::track_vertex_forces(bool on) {
  if (on) vertex_force_.assign(mesh_.vertices.size(), Vec3{});
  else vertex_force_.clear();
}

void MeshWall::rebuild(const ParticleData& p, double skin, int history_size,
                       const std::vector<std::uint32_t>* new_to_old) {
  const std::size_t n = p.n_owned();
  double r_max = 0.0;
  for (std::size_t i = 0; i < n; ++i) r_max = std::max(r_max, p.radius[i]);
  const double reach = r_max + skin;

  // Bin triangles (bounding boxes grown by the reach) into a grid over the particles' box.
  Vec3 lo{1e300, 1e300, 1e300}, hi{-1e300, -1e300, -1e300};
  for (std::size_t i = 0; i < n; ++i) {
    lo.x = std::min(lo.x, p.x[i]); hi.x = std::max(hi.x, p.x[i]);
    lo.y = std::min(lo.y, p.y[i]); hi.y = std::max(hi.y, p.y[i]);
    lo.z = std::min(lo.z, p.z[i]); hi.z = std::max(hi.z, p.z[i]);
  }
  std::vector<std::uint32_t> offset(n + 1, 0), tris;
  std::vector<double> hist;
  near_.clear();
  near_ref_.clear();
  cand_d0_.clear();
  std::vector<std::uint8_t> active;
  if (n > 0) {
    double h = std::max(2.0 * reach, 1e-12);
    int nx, ny, nz;
    const double max_cells = 8.0 * static_cast<double>(n) + 27.0;
    for (;;) {
      nx = static_cast<int>(std::floor((hi.x - lo.x) / h)) + 1;
      ny = static_cast<int>(std::floor((hi.y - lo.y) / h)) + 1;
      nz = static_cast<int>(std::floor((hi.z - lo.z) / h)) + 1;
      if (static_cast<double>(nx) * ny * nz <= max_cells) break;
      h *= 1.26;
    }
    const std::size_t nc = static_cast<std::size_t>(nx) * ny * nz;
    auto cell_range = [&](double a, double b, double o, int nmax, int& i0, int& i1) {
      i0 = static_cast<int>(std::floor((a - o) / h));
      i1 = static_cast<int>(std::floor((b - o) / h));
      i0 = std::max(i0, 0);
      i1 = std::min(i1, nmax - 1);
      return i0 <= i1;
    };
    std::vector<std::uint32_t> cstart(nc + 1, 0);
    std::vector<std::uint32_t> citems;
    for (int pass = 0; pass < 2; ++pass) {
      std::vector<std::uint32_t> fill;
      if (pass == 1) {
        for (std::size_t c = 0; c < nc; ++c) cstart[c + 1] += cstart[c];
        citems.resize(cstart[nc]);
        fill.assign(cstart.begin(), cstart.end() - 1);
      }
      for (std::size_t t = 0; t < mesh_.n_triangles(); ++t) {
        Vec3 a = mesh_.vertex(t, 0), b = mesh_.vertex(t, 1), c = mesh_.vertex(t, 2);
        const double x0 = std::min({a.x, b.x, c.x}) - reach, x1 = std::max({a.x, b.x, c.x}) + reach;
        const double y0 = std::min({a.y, b.y, c.y}) - reach, y1 = std::max({a.y, b.y, c.y}) + reach;
        const double z0 = std::min({a.z, b.z, c.z}) - reach, z1 = std::max({a.z, b.z, c.z}) + reach;
        int ix0, ix1, iy0, iy1, iz0, iz1;
        if (!cell_range(x0, x1, lo.x, nx, ix0, ix1) || !cell_range(y0, y1, lo.y, ny, iy0, iy1) ||
            !cell_range(z0, z1, lo.z, nz, iz0, iz1))
          continue;
        for (int iz = iz0; iz <= iz1; ++iz)
          for (int iy = iy0; iy <= iy1; ++iy)
            for (int ix = ix0; ix <= ix1; ++ix) {
              const std::size_t cidx = (static_cast<std::size_t>(iz) * ny + iy) * nx + ix;
              if (pass == 0) ++cstart[cidx + 1];
              else citems[fill[cidx]++] = static_cast<std::uint32_t>(t);
            }
      }
    }
    std::vector<std::pair<std::uint32_t, double>> found;  // candidates of one particle
    for (std::size_t i = 0; i < n; ++i) {  // owned range
      const Vec3 x = p.position(i);
      const int ix = std::clamp(static_cast<int>((x.x - lo.x) / h), 0, nx - 1);
      const int iy = std::clamp(static_cast<int>((x.y - lo.y) / h), 0, ny - 1);
      const int iz = std::clamp(static_cast<int>((x.z - lo.z) / h), 0, nz - 1);
      const std::size_t cidx = (static_cast<std::size_t>(iz) * ny + iy) * nx + ix;
      const double lim = p.radius[i] + skin;
      found.clear();
      for (std::uint32_t k = cstart[cidx]; k < cstart[cidx + 1]; ++k) {
        const std::uint32_t t = citems[k];
        int region;
        Vec3 bary;
        const Vec3 q = closest_point_on_triangle(x, mesh_.vertex(t, 0), mesh_.vertex(t, 1),
                                                 mesh_.vertex(t, 2), region, bary);
        const double d2 = norm2(x - q);
        if (d2 < lim * lim) found.push_back({t, d2});
      }
      offset[i + 1] = offset[i] + static_cast<std::uint32_t>(found.size());
      if (found.empty()) continue;
      std::sort(found.begin(), found.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
      near_.push_back(static_cast<std::uint32_t>(i));
      near_ref_.push_back(x);
      for (const auto& [t, d2] : found) {
        tris.push_back(t);
        const double d = std::sqrt(d2);
        float f = static_cast<float>(d);  // rounded down: a lower bound
        if (static_cast<double>(f) > d) f = std::nextafter(f, 0.0f);
        cand_d0_.push_back(f);
      }
    }
  }
  hist.assign(tris.size() * history_size, 0.0);
  active.assign(tris.size(), 0);
  // Carry history over from the previous candidates of the same particle and triangle.
  if (rebuilt_once_ && history_size == hsize_) {
    const std::size_t n_old = cand_offset_.empty() ? 0 : cand_offset_.size() - 1;
    for (std::size_t i = 0; i < n; ++i) {
      const std::size_t oi = new_to_old ? (*new_to_old)[i] : i;
      if (oi >= n_old) continue;
      const auto beg = cand_tri_.begin() + cand_offset_[oi];
      const auto end = cand_tri_.begin() + cand_offset_[oi + 1];
      for (std::uint32_t k = offset[i]; k < offset[i + 1]; ++k) {
        const auto it = std::lower_bound(beg, end, tris[k]);
        if (it == end || *it != tris[k]) continue;
        const std::size_t ok = static_cast<std::size_t>(it - cand_tri_.begin());
        active[k] = cand_active_[ok];
        for (int c = 0; c < history_size; ++c) hist[k * history_size + c] = cand_hist_[ok * hsize_ + c];
      }
    }
  }
  hsize_ = history_size;
  cand_offset_ = std::move(offset);
  cand_tri_ = std::move(tris);
  cand_hist_ = std::move(hist);
  cand_active_ = std::move(active);
  vertex_at_rebuild_ = mesh_.vertices;
  ++geometry_version_;
  filter_valid_ = true;
  rebuilt_once_ = true;
}

void MeshWall::compute(ForceContext& ctx) {
  with_contact_law(ctx.options, [&](const auto& law) { compute_with(ctx, law); });
}

template <typename Law>
void MeshWall::compute_with(ForceContext& ctx, const Law& law) {
  ParticleData& p = ctx.particles;
  const std::size_t n = std::min(p.n_owned(), cand_offset_.empty() ? 0 : cand_offset_.size() - 1);
  struct Hit {
    std::uint32_t k;  // candidate slot
    int region;
    double d2;
    Vec3 q, bary;
  };
  constexpr int kMaxHits = 16;
  Hit hits[kMaxHits];
  WallContactBatch batch;
  auto flush = [&]() {
    batch.flush(ctx, law, material(), [&](std::size_t k, const Vec3& ftot) {
      const Vec3 c{batch.cx[k], batch.cy[k], batch.cz[k]};
      add_load(c, -ftot, Law::kTangentStiffness * batch.kn[k], batch.gamma_n[k]);
      const std::uint32_t t = batch.triangle[k];
      tri_force_[t] -= ftot;
      if (!vertex_force_.empty()) {
        const auto& tri = mesh_.triangles[t];
        vertex_force_[tri[0]] -= ftot * batch.bx[k];
        vertex_force_[tri[1]] -= ftot * batch.by[k];
        vertex_force_[tri[2]] -= ftot * batch.bz[k];
      }
    });
  };
  // The distance filter (see near_): candidates farther than `reach` at the rebuild are
  // skipped. The relative margin covers the rounding of the distances.
  const bool filter = filter_valid_ && near_.size() == near_ref_.size();
  const double wall_moved = filter ? displacement_since_rebuild() : 0.0;
  const std::size_t n_visit = filter ? near_.size() : n;
  for (std::size_t j = 0; j < n_visit; ++j) {
    const std::size_t i = filter ? near_[j] : j;  // owned range, ascending
    if (i >= n) break;
    const std::uint32_t k0 = cand_offset_[i], k1 = cand_offset_[i + 1];
    if (k0 == k1) continue;
    const Vec3 x = p.position(i);
    const double r = p.radius[i];
    const double reach =
        filter ? (r + norm(x - near_ref_[j]) + wall_moved) * (1.0 + 1e-9) : std::numeric_limits<double>::max();
    int nh = 0;
    if (!p.fixed[i]) {
      for (std::uint32_t k = k0; k < k1; ++k) {
        if (filter && cand_d0_[k] > reach) continue;
        const std::uint32_t t = cand_tri_[k];
        Hit h;
        h.k = k;
        h.q = closest_point_on_triangle(x, mesh_.vertex(t, 0), mesh_.vertex(t, 1),
                                        mesh_.vertex(t, 2), h.region, h.bary);
        h.d2 = norm2(x - h.q);
        if (h.d2 >= r * r || nh == kMaxHits) continue;
        h.region = region_from_bary(h.bary, h.region);
        // Insert sorted by distance (nearest first); ties broken by candidate order.
        int pos = nh++;
        while (pos > 0 && hits[pos - 1].d2 > h.d2) {
          hits[pos] = hits[pos - 1];
          --pos;
        }
        hits[pos] = h;
      }
    }
    // Keep a hit unless its edge/vertex belongs to a triangle already accepted; accepted
    // hits are compacted to the front of `hits`.
    int na = 0;
    for (int a = 0; a < nh; ++a) {
      std::uint32_t fv[2] = {0, 0};
      const auto& tri = mesh_.triangles[cand_tri_[hits[a].k]];
      const int nf = feature_vertices(tri, hits[a].region, fv);
      bool shadowed = false;
      for (int b = 0; b < na && nf > 0 && !shadowed; ++b) {
        const auto& other = mesh_.triangles[cand_tri_[hits[b].k]];
        shadowed = has_vertex(other, fv[0]) && (nf == 1 || has_vertex(other, fv[1]));
      }
      // A contact on a neighbour (a shared vertex) of an accepted triangle whose contact
      // normal is within 1 degree of the accepted one is the same contact: a sphere near the
      // shared edge or vertex of nearly coplanar triangles (a slightly deformed FE surface)
      // would otherwise be pushed by two faces, or a face and an edge, with twice the force.
      // On a flat mesh such hits are already shadowed by the feature rule above; real
      // corners (ribs, teeth, the 2.8-degree facets of the rings) are far steeper and keep
      // both contacts.
      if (!shadowed) {
        constexpr double kCosSameContact = 0.99984769515639;  // cos(1 deg)
        const Vec3 na_dir = x - hits[a].q;
        for (int b = 0; b < na && !shadowed; ++b) {
          const auto& other = mesh_.triangles[cand_tri_[hits[b].k]];
          if (!has_vertex(other, tri[0]) && !has_vertex(other, tri[1]) && !has_vertex(other, tri[2])) continue;
          const Vec3 nb_dir = x - hits[b].q;
          shadowed = dot(na_dir, nb_dir) > kCosSameContact * std::sqrt(hits[a].d2 * hits[b].d2);
        }
      }
      if (!shadowed) hits[na++] = hits[a];
    }
    // Slots active last step but not in contact now: their history may pass to a new
    // contact of the same particle (a sphere rolling from one triangle onto the next).
    for (int a = 0; a < na; ++a) {
      const std::uint32_t k = hits[a].k;
      if (cand_active_[k]) continue;
      for (std::uint32_t kk = k0; kk < k1; ++kk) {
        if (!cand_active_[kk] || kk == k) continue;
        bool still = false;
        for (int b = 0; b < na; ++b) still = still || hits[b].k == kk;
        if (still) continue;
        for (int c = 0; c < hsize_; ++c) {
          cand_hist_[k * hsize_ + c] = cand_hist_[kk * hsize_ + c];
          cand_hist_[kk * hsize_ + c] = 0.0;
        }
        cand_active_[kk] = 0;
        break;
      }
      cand_active_[k] = 2;  // mark as in contact this step
    }
    for (int a = 0; a < na; ++a) cand_active_[hits[a].k] = 2;
    // Clear slots no longer in contact; then mark this step's contacts as active.
    for (std::uint32_t k = k0; k < k1; ++k) {
      if (cand_active_[k] == 2) {
        cand_active_[k] = 1;
      } else if (cand_active_[k] == 1 || nonzero(&cand_hist_[k * hsize_], hsize_)) {
        cand_active_[k] = 0;
        for (int c = 0; c < hsize_; ++c) cand_hist_[k * hsize_ + c] = 0.0;
      }
    }
    for (int a = 0; a < na; ++a) {
      const Hit& h = hits[a];
      const std::uint32_t t = cand_tri_[h.k];
      const double d = std::sqrt(h.d2);
      const Vec3 nrm = d > 0.0 ? (x - h.q) / d : mesh_.normal(t);
      Vec3 vw = velocity();
      if (!vertex_velocity_.empty()) {
        const auto& tri = mesh_.triangles[t];
        vw = vertex_velocity_[tri[0]] * h.bary.x + vertex_velocity_[tri[1]] * h.bary.y +
             vertex_velocity_[tri[2]] * h.bary.z;
      }
      batch.push(ctx, material(), i, r - d, nrm, h.q, vw, &cand_hist_[h.k * hsize_], t, h.bary);
      if (batch.full()) flush();
    }
  }
  flush();
}

// ---------------------------------------------------------------------------------------
namespace {
// Each value in turn, in the checkpoint's order (bin::put / get, bin::put_array / get_array).
template <class... T>
void put_each(std::ostream& out, const T&... v) {
  (bin::put(out, v), ...);
}
template <class... T>
void get_each(std::istream& in, T&... v) {
  (bin::get(in, v), ...);
}
template <class... T>
void put_arrays(std::ostream& out, const T&... v) {
  (bin::put_array(out, v), ...);
}
template <class... T>
void get_arrays(std::istream& in, T&... v) {
  (bin::get_array(in, v), ...);
}
}  // namespace

void Wall::save(std::ostream& out) const {
  bin::put_string(out, name_);
  put_each(out, velocity_, force_, torque_, torque_ref_, stiffness_, damping_, moved_);
}

void Wall::load(std::istream& in) {
  std::string name;
  bin::get_string(in, name);
  if (name != name_)
    throw InputError("checkpoint holds wall '" + name + "' where this run has '" + name_ + "'");
  get_each(in, velocity_, force_, torque_, torque_ref_, stiffness_, damping_, moved_);
}

void PrimitiveWall::save(std::ostream& out) const {
  Wall::save(out);
  bin::put(out, hsize_);
  put_arrays(out, history_, near_);
}

void PrimitiveWall::load(std::istream& in) {
  Wall::load(in);
  bin::get(in, hsize_);
  get_arrays(in, history_, near_);
}

void PlaneWall::save(std::ostream& out) const {
  PrimitiveWall::save(out);
  put_each(out, point_, normal_);
}

void PlaneWall::load(std::istream& in) {
  PrimitiveWall::load(in);
  get_each(in, point_, normal_);
}

void CylinderWall::save(std::ostream& out) const {
  PrimitiveWall::save(out);
  put_each(out, cx_, cy_, radius_, z_min_, z_max_);
}

void CylinderWall::load(std::istream& in) {
  PrimitiveWall::load(in);
  get_each(in, cx_, cy_, radius_, z_min_, z_max_);
}

void MeshWall::save(std::ostream& out) const {
  Wall::save(out);
  put_arrays(out, mesh_.vertices, mesh_.triangles, vertex_velocity_, vertex_at_rebuild_, tri_force_, cand_offset_,
             cand_tri_, cand_hist_, cand_active_);
  put_each(out, hsize_, rebuilt_once_);
}

void MeshWall::load(std::istream& in) {
  Wall::load(in);
  const std::size_t n_tri = mesh_.n_triangles();
  get_arrays(in, mesh_.vertices, mesh_.triangles);
  if (mesh_.n_triangles() != n_tri)
    throw InputError("checkpoint: mesh of wall '" + name() + "' differs from this run's");
  get_arrays(in, vertex_velocity_, vertex_at_rebuild_, tri_force_, cand_offset_, cand_tri_, cand_hist_, cand_active_);
  get_each(in, hsize_, rebuilt_once_);
  filter_valid_ = false;
  ++geometry_version_;
}

}  // namespace dem

// ---------------------------------------------------------------------------------------
// Distributed runs: loads as values to be summed over the processes, history with particles.
namespace dem {

namespace {
void append_vec(std::vector<double>& out, const Vec3& v) {
  out.push_back(v.x); out.push_back(v.y); out.push_back(v.z);
}
Vec3 read_vec(const double*& in) {
  const Vec3 v{in[0], in[1], in[2]};
  in += 3;
  return v;
}
}  // namespace

void Wall::append_load(std::vector<double>& out, bool) const {
  append_vec(out, force_);
  append_vec(out, torque_);
  out.push_back(stiffness_);
  out.push_back(damping_);
}

const double* Wall::assign_load(const double* in, bool) {
  force_ = read_vec(in);
  torque_ = read_vec(in);
  stiffness_ = *in++;
  damping_ = *in++;
  return in;
}

// The vertex loads (tracked for a coupling, which reads them every step) always; the
// triangle loads (output only) with detail.
void MeshWall::append_load(std::vector<double>& out, bool detail) const {
  Wall::append_load(out, detail);
  if (detail)
    for (const Vec3& f : tri_force_) append_vec(out, f);
  for (const Vec3& f : vertex_force_) append_vec(out, f);
}

const double* MeshWall::assign_load(const double* in, bool detail) {
  in = Wall::assign_load(in, detail);
  if (detail)
    for (Vec3& f : tri_force_) f = read_vec(in);
  for (Vec3& f : vertex_force_) f = read_vec(in);
  return in;
}

void PrimitiveWall::pack_history(std::size_t i, std::vector<double>& out) const {
  if (history_.size() < (i + 1) * static_cast<std::size_t>(hsize_)) {
    out.insert(out.end(), static_cast<std::size_t>(hsize_), 0.0);
    return;
  }
  const double* h = &history_[i * hsize_];
  out.insert(out.end(), h, h + hsize_);
}

void PrimitiveWall::unpack_history(std::size_t n, std::vector<const double*>& records) {
  history_.assign(n * hsize_, 0.0);
  for (std::size_t i = 0; i < n; ++i) {
    std::copy(records[i], records[i] + hsize_, &history_[i * hsize_]);
    records[i] += hsize_;
  }
}

// Record: the number of candidates c, then per candidate its triangle, its active flag and
// its history.
void MeshWall::pack_history(std::size_t i, std::vector<double>& out) const {
  const std::size_t n_old = cand_offset_.empty() ? 0 : cand_offset_.size() - 1;
  if (i >= n_old) {
    out.push_back(0.0);
    return;
  }
  out.push_back(static_cast<double>(cand_offset_[i + 1] - cand_offset_[i]));
  for (std::uint32_t k = cand_offset_[i]; k < cand_offset_[i + 1]; ++k) {
    out.push_back(static_cast<double>(cand_tri_[k]));
    out.push_back(static_cast<double>(cand_active_[k]));
    out.insert(out.end(), cand_hist_.begin() + static_cast<std::ptrdiff_t>(k) * hsize_,
               cand_hist_.begin() + static_cast<std::ptrdiff_t>(k + 1) * hsize_);
  }
}

void MeshWall::unpack_history(std::size_t n, std::vector<const double*>& records) {
  cand_offset_.assign(n + 1, 0);
  cand_tri_.clear();
  cand_active_.clear();
  cand_hist_.clear();
  for (std::size_t i = 0; i < n; ++i) {
    const double*& r = records[i];
    const auto c = static_cast<std::size_t>(*r++);
    for (std::size_t k = 0; k < c; ++k) {
      cand_tri_.push_back(static_cast<std::uint32_t>(r[0]));
      cand_active_.push_back(static_cast<std::uint8_t>(r[1]));
      cand_hist_.insert(cand_hist_.end(), r + 2, r + 2 + hsize_);
      r += 2 + hsize_;
    }
    cand_offset_[i + 1] = static_cast<std::uint32_t>(cand_tri_.size());
  }
  filter_valid_ = false;
  rebuilt_once_ = true;
}

}  // namespace dem
