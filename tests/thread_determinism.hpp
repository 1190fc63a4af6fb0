// Test helper: renders a scene on one thread and on two and expects the same bytes (radiance and
// mask) from both.
#pragma once

#include <gtest/gtest.h>

#include <cstring>
#include <utility>

#include "hmd/sim/renderer.hpp"

namespace hmd::test {

/// The one-thread and the two-thread render of `scene` with `options` (its thread count ignored).
inline std::pair<sim::RenderResult, sim::RenderResult> expect_same_on_one_and_two_threads(
    const sim::Scene& scene, sim::RenderOptions options) {
  options.threads = 1;
  sim::RenderResult one = sim::render(scene, options);
  options.threads = 2;
  sim::RenderResult two = sim::render(scene, options);
  EXPECT_EQ(one.radiance.size(), two.radiance.size());
  if (one.radiance.size() == two.radiance.size()) {
    EXPECT_EQ(0, std::memcmp(one.radiance.data(), two.radiance.data(), one.radiance.size() * sizeof(float)));
  }
  EXPECT_EQ(one.mask, two.mask);
  return {std::move(one), std::move(two)};
}

}  // namespace hmd::test
