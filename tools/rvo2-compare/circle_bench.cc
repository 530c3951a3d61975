// RVO2's ORCA step on primo's `circle` set-up, timed per agent-step (tools/rvo2-compare/run.sh).
// Usage: circle_bench AGENTS RING_RADIUS_M AGENT_RADIUS_M MAX_SPEED PREF_SPEED NEIGHBOUR_DIST_M
//        HORIZON_SECS FRAMES FPS
// Prints one JSON object: ns per agent-step over the FRAMES steps (setup excluded).
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <vector>

#include "RVO.h"

int main(int argc, char **argv) {
  if (argc != 10) {
    std::fprintf(stderr, "usage: circle_bench AGENTS RING_RADIUS_M AGENT_RADIUS_M MAX_SPEED "
                         "PREF_SPEED NEIGHBOUR_DIST_M HORIZON_SECS FRAMES FPS\n");
    return 2;
  }
  const std::size_t n = std::strtoul(argv[1], nullptr, 10);
  const float ring = std::strtof(argv[2], nullptr);
  const float radius = std::strtof(argv[3], nullptr);
  const float max_speed = std::strtof(argv[4], nullptr);
  const float pref_speed = std::strtof(argv[5], nullptr);
  const float neighbour = std::strtof(argv[6], nullptr);
  const float horizon = std::strtof(argv[7], nullptr);
  const int frames = std::atoi(argv[8]);
  const float fps = std::strtof(argv[9], nullptr);
  RVO::RVOSimulator sim;
  sim.setTimeStep(1.0F / fps);
  // The same neighbour count as primo's avoidance (MAX_NEIGHBOURS = 12).
  sim.setAgentDefaults(neighbour, 12U, horizon, horizon, radius, max_speed);
  std::vector<RVO::Vector2> goals;
  const double two_pi = 6.283185307179586;
  for (std::size_t i = 0; i < n; ++i) {
    const double t = two_pi * static_cast<double>(i) / static_cast<double>(n);
    RVO::Vector2 p(static_cast<float>(ring * std::cos(t)), static_cast<float>(ring * std::sin(t)));
    sim.addAgent(p);
    goals.push_back(-p);
  }
  auto start = std::chrono::steady_clock::now();
  for (int f = 0; f < frames; ++f) {
    for (std::size_t i = 0; i < n; ++i) {
      RVO::Vector2 g = goals[i] - sim.getAgentPosition(i);
      const float d = RVO::abs(g);
      sim.setAgentPrefVelocity(i, d > 1e-6F ? g * (pref_speed / d) : RVO::Vector2());
    }
    sim.doStep();
  }
  const double secs =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  double moved = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    moved += RVO::abs(sim.getAgentPosition(i) + goals[i]);
  }
  std::printf("{\"agents\": %zu, \"frames\": %d, \"ns_per_agent_step\": %.1f, "
              "\"mean_distance_walked_m\": %.3f}\n",
              n, frames, secs * 1e9 / (static_cast<double>(n) * frames), moved / n);
  return 0;
}
