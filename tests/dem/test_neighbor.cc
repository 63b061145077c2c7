// The Verlet list against a brute-force N^2 list, and contact history across rebuilds and
// re-sorting.
#include <gtest/gtest.h>

#include <algorithm>
#include <random>
#include <set>
#include <utility>

#include "dem/neighbor_list.h"

using namespace dem;

namespace {

ParticleData random_cloud(std::size_t n, std::mt19937& rng) {
  std::uniform_real_distribution<double> pos(0.0, 0.03), rad(0.4e-3, 1.2e-3);
  ParticleData p;
  for (std::size_t i = 0; i < n; ++i)
    p.add(static_cast<std::int64_t>(i) + 100, {pos(rng), pos(rng), 0.5 * pos(rng)}, rad(rng), 2500, 0);
  return p;
}

using IdPair = std::pair<std::int64_t, std::int64_t>;

std::set<IdPair> brute_force(const ParticleData& p, double skin) {
  std::set<IdPair> s;
  for (std::size_t i = 0; i < p.size(); ++i)
    for (std::size_t j = i + 1; j < p.size(); ++j) {
      const double d = norm(p.position(i) - p.position(j));
      if (d < p.radius[i] + p.radius[j] + skin)
        s.insert({std::min(p.id[i], p.id[j]), std::max(p.id[i], p.id[j])});
    }
  return s;
}

std::set<IdPair> from_list(const ParticleData& p, const NeighborList& nl) {
  std::set<IdPair> s;
  for (std::size_t i = 0; i < p.n_owned(); ++i)
    for (std::uint32_t k = nl.offsets()[i]; k < nl.offsets()[i + 1]; ++k) {
      const std::uint32_t j = nl.neighbors()[k];
      EXPECT_GT(j, i);
      const IdPair pr{std::min(p.id[i], p.id[j]), std::max(p.id[i], p.id[j])};
      EXPECT_TRUE(s.insert(pr).second) << "pair listed twice";
    }
  return s;
}

// History value that identifies a pair: antisymmetric in the order of the two ids.
double tag(std::int64_t a, std::int64_t b, int c) { return (a < b ? 1.0 : -1.0) * (std::min(a, b) * 10000.0 + std::max(a, b) + 0.1 * c); }

}  // namespace

TEST(NeighborList, EqualsBruteForceIncludingAfterResort) {
  std::mt19937 rng(12345);
  ParticleData p = random_cloud(3000, rng);
  const double skin = 0.3e-3;
  NeighborList nl(skin, 3);
  nl.build(p);
  const auto ref0 = brute_force(p, skin);
  EXPECT_GT(ref0.size(), 3000u);
  EXPECT_EQ(from_list(p, nl), ref0);

  // Tag each pair's history with its ids (as stored: lower index relative to higher).
  auto fill_tags = [&] {
    for (std::size_t i = 0; i < p.n_owned(); ++i)
      for (std::uint32_t k = nl.offsets()[i]; k < nl.offsets()[i + 1]; ++k)
        for (int c = 0; c < 3; ++c) nl.history()[k * 3 + c] = tag(p.id[i], p.id[nl.neighbors()[k]], c);
  };
  fill_tags();

  // Move particles a little, re-sort by cell and rebuild.
  std::normal_distribution<double> jitter(0.0, 0.05e-3);
  for (std::size_t i = 0; i < p.size(); ++i) {
    p.x[i] += jitter(rng); p.y[i] += jitter(rng); p.z[i] += jitter(rng);
  }
  const std::vector<std::uint32_t> order = nl.sort_order(p);
  bool changed = false;
  for (std::size_t k = 0; k < order.size(); ++k) changed = changed || order[k] != k;
  EXPECT_TRUE(changed) << "the random cloud should not already be in cell order";
  const auto ref1 = brute_force(p, skin);
  p.permute(order);
  nl.build(p, &order);
  EXPECT_EQ(from_list(p, nl), ref1);

  // Every pair present before and after carries its tagged history, with the sign following
  // the storage order; new pairs start from zero.
  std::size_t carried = 0;
  for (std::size_t i = 0; i < p.n_owned(); ++i)
    for (std::uint32_t k = nl.offsets()[i]; k < nl.offsets()[i + 1]; ++k) {
      const std::int64_t a = p.id[i], b = p.id[nl.neighbors()[k]];
      const bool existed = ref0.count({std::min(a, b), std::max(a, b)}) > 0;
      for (int c = 0; c < 3; ++c) {
        const double h = nl.history()[k * 3 + c];
        if (existed) EXPECT_DOUBLE_EQ(h, tag(a, b, c)); else EXPECT_EQ(h, 0.0);
      }
      carried += existed;
    }
  EXPECT_GT(carried, ref0.size() * 9 / 10);

  // A second rebuild without re-sorting keeps history as well.
  fill_tags();
  nl.build(p);
  for (std::size_t i = 0; i < p.n_owned(); ++i)
    for (std::uint32_t k = nl.offsets()[i]; k < nl.offsets()[i + 1]; ++k)
      EXPECT_DOUBLE_EQ(nl.history()[k * 3], tag(p.id[i], p.id[nl.neighbors()[k]], 0));
}

TEST(NeighborList, RebuildTriggeredByHalfSkinDisplacement) {
  std::mt19937 rng(7);
  ParticleData p = random_cloud(200, rng);
  NeighborList nl(0.2e-3, 3);
  nl.build(p);
  EXPECT_FALSE(nl.needs_rebuild(p));
  p.x[17] += 0.099e-3;
  EXPECT_FALSE(nl.needs_rebuild(p));
  p.x[17] += 0.002e-3;
  EXPECT_TRUE(nl.needs_rebuild(p));
  p.x[17] -= 0.05e-3;
  EXPECT_FALSE(nl.needs_rebuild(p));
  EXPECT_TRUE(nl.needs_rebuild(p, 0.06e-3)) << "wall motion counts against the skin";
}
