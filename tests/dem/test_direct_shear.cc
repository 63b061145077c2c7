// DirectShear set-up: a prepared specimen sheared with another boundary friction.
#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include <unistd.h>

#include "dem/direct_shear.h"

using namespace dem;

namespace {
DirectShearConfig small_box() {
  DirectShearConfig c;
  c.diameter = 12e-3;
  c.height = 6e-3;
  c.n_particles = 60;
  c.cloud_height_factor = 2.0;
  c.measurement_radius = 0.0;
  return c;
}
}  // namespace

// One specimen, several boundary frictions (issue: "one specimen can be sheared with several
// plate types, normal stresses or boundary frictions"): loading the specimen keeps its
// particles but takes the friction coefficients and the normal stress of the new
// configuration, not those stored in the checkpoint.
TEST(DirectShearSpecimen, LoadTakesTheNewBoundaryFriction) {
  const std::string path =
      (std::filesystem::temp_directory_path() / ("gb_specimen_" + std::to_string(getpid()) + ".ckpt")).string();
  DirectShearConfig a = small_box();
  a.plate.friction = 0.0;
  a.box.friction = 0.1;
  DirectShear first(a);
  first.simulation().run(10);
  first.simulation().save_checkpoint(path, first.state().serialise());
  const int mp = first.simulation().materials().find("particle");
  const int mpl = first.simulation().materials().find("plate");
  const int mb = first.simulation().materials().find("box");
  ASSERT_GE(mp, 0);
  ASSERT_GE(mpl, 0);
  ASSERT_GE(mb, 0);
  EXPECT_DOUBLE_EQ(first.simulation().materials().pair(mp, mpl).friction, 0.0);

  DirectShearConfig b = small_box();
  b.plate.friction = 10.0;
  b.box.friction = 0.176;
  b.normal_stress = 100e3;
  DirectShear second(b);
  second.load_specimen(path);
  std::filesystem::remove(path);
  const MaterialTable& m = second.simulation().materials();
  EXPECT_EQ(second.simulation().step_count(), 10u);  // the specimen's state was loaded
  EXPECT_DOUBLE_EQ(m.pair(mp, mpl).friction, 10.0);
  EXPECT_DOUBLE_EQ(m.pair(mpl, mp).friction, 10.0);
  EXPECT_NEAR(m.pair(mp, mb).friction, 0.176, 1e-12);
  EXPECT_NEAR(m.pair(mp, mp).friction, b.particle.friction, 1e-12);
  EXPECT_DOUBLE_EQ(second.config().normal_stress, 100e3);
}
