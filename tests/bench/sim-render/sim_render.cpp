// toolchain/run bench sim-render: the rover simulator's rendering speed (tests/bench/sim-render/README.md).
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <string>
#include <vector>

#include <unistd.h>

#include "cairn/bench/bench_report.hpp"
#include "cairn/sim/rover_random.hpp"
#include "cairn/sim/rover_recording.hpp"
#include "cairn/vision/lens_models.hpp"

namespace {

double cpu_seconds(clockid_t clock) {
  timespec ts{};
  clock_gettime(clock, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

double wall_seconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

}  // namespace

int main(int argc, char** argv) {
  cairn::bench::BenchReport report("sim-render", argc, argv);
  int frames = 60, threads = 2;
  double duration = 20.0;
  for (int i = 1; i < argc; ++i) {
    const bool has_value = i + 1 < argc;
    if (std::strcmp(argv[i], "--frames") == 0 && has_value) {
      frames = std::max(1, std::atoi(argv[++i]));
    } else if (std::strcmp(argv[i], "--duration") == 0 && has_value) {
      duration = std::max(1.0, std::atof(argv[++i]));
    } else if (std::strcmp(argv[i], "--threads") == 0 && has_value) {
      threads = std::max(1, std::atoi(argv[++i]));
    } else {
      std::fprintf(stderr, "usage: cairn-bench-sim-render [--frames N] [--duration S] [--threads T] [--json PATH]\n");
      return 2;
    }
  }
  using namespace cairn::sim;
  RoverOptions o;
  o.seed = 1;

  // 1. The renderer alone, one thread, frames spread over the whole route.
  const RoverWorld world(o);
  cairn::vision::LensStorage lens;
  if (!ok(cairn::vision::make_lens(rover_lens(o), lens))) return 1;
  const Renderer renderer(world.scene(), *lens.get(), o.render);
  std::vector<std::uint8_t> img(static_cast<std::size_t>(o.width * o.height));
  const double T = world.trajectory().duration();
  const double w0 = wall_seconds(), c0 = cpu_seconds(CLOCK_THREAD_CPUTIME_ID);
  for (int k = 0; k < frames; ++k) {
    const double t = T * (k + 0.5) / frames;
    Eigen::Matrix3d R;
    Eigen::Vector3d p;
    world.camera_pose(t, R, p);
    renderer.render(R, p, hash3(1, k, 0xbe), img.data());
  }
  const double render_wall = (wall_seconds() - w0) / frames;
  const double render_cpu = (cpu_seconds(CLOCK_THREAD_CPUTIME_ID) - c0) / frames;
  std::printf("renderer, 1 thread, %d frames over the route: %.1f ms/frame wall, %.1f ms/frame CPU\n", frames,
              1e3 * render_wall, 1e3 * render_cpu);

  // 2. The whole generator for the first seconds of the route.
  const auto dir = std::filesystem::temp_directory_path() / ("cairn-bench-sim-render-" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  o.out = dir;
  o.duration = duration;
  o.threads = threads;
  const double w1 = wall_seconds(), c1 = cpu_seconds(CLOCK_PROCESS_CPUTIME_ID);
  const RoverStats s = generate_rover_recording(o);
  const double gen_wall = wall_seconds() - w1, gen_cpu = cpu_seconds(CLOCK_PROCESS_CPUTIME_ID) - c1;
  std::filesystem::remove_all(dir);
  const double fps = s.frames / gen_wall;
  const double cpu_per_frame = gen_cpu / s.frames;
  const double projected = 1800.0 / fps;
  const double projected_idle = 1800.0 * cpu_per_frame / 2.0;
  std::printf("generator, %d threads, %.0f s (%zu frames): %.1f s wall, %.1f frames/s, %.1f ms CPU/frame\n", threads,
              duration, s.frames, gen_wall, fps, 1e3 * cpu_per_frame);
  std::printf("projected 2-minute recording (1800 frames): %.0f s as measured, %.0f s on 2 idle cores (target < 120 s)\n",
              projected, projected_idle);
  report.metric("render_ms_per_frame", 1e3 * render_wall);
  report.metric("render_cpu_ms_per_frame", 1e3 * render_cpu);
  report.metric("generator_frames_per_s", fps);
  report.metric("generator_cpu_ms_per_frame", 1e3 * cpu_per_frame);
  report.metric("generator_threads", threads);
  report.metric("projected_2min_s", projected);
  report.metric("projected_2min_idle_2core_s", projected_idle);
  return report.write() ? 0 : 1;
}
