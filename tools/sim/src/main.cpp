// cairn-sim: the ground-side simulators.
//   cairn-sim rover --out DIR [--seed N] [--duration S] [--preset mars-yard|mars-yard-fisheye] [--route FILE]
//                   [--width W] [--height H] [--fps F] [--lens pinhole|fisheye|omni] [--threads N] [--no-camera]
//                   [--speed V] [--terrain mars-yard|ripples] [--slip-episodes N]
// Writes a synthetic Mars-yard recording (tools/sim/README.md).
//   cairn-sim paper --path u|s|lost|s+r --test 1..6 [--runs N] [--seed S] [--frames F] [--descriptors SIGMA]
//                   [--tum FILE] [--json]
// Runs the paper's simulation study (spec §7.1) with cairn's estimator and prints one line per run and the
// mean, std and failure percentage over the runs (mean and std over the runs that did not fail).
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iostream>
#include <stdexcept>
#include <string>
#include <string_view>

#include "cairn/sim/paper_study.hpp"
#include "cairn/sim/rover_recording.hpp"

namespace {

int usage(const char* why) {
  if (why != nullptr) std::fprintf(stderr, "cairn-sim: %s\n", why);
  std::fprintf(stderr,
               "usage: cairn-sim paper --path u|s|lost|s+r --test 1..6 [--runs N] [--seed S] [--frames F]\n"
               "                       [--descriptors SIGMA] [--project-rho F] [--keep-mirrored] [--persistent-body-points]\n"
               "                       [--update-iterations K] [--release-ratio R] [--tum FILE] [--json]\n"
               "       cairn-sim rover --out DIR [--seed N] [--duration S] [--preset mars-yard|mars-yard-fisheye]\n"
               "                       [--route FILE] [--width W] [--height H] [--fps F] [--lens pinhole|fisheye|omni]\n"
               "                       [--threads N] [--no-camera] [--rock-max-radius M] [--rock-density D]\n"
               "                       [--speed V] [--terrain mars-yard|ripples] [--slip-episodes N]\n");
  return 2;
}

bool parse_int(const char* text, long min, long max, long& out) {
  char* end = nullptr;
  const long v = std::strtol(text, &end, 10);
  if (end == text || *end != '\0' || v < min || v > max) return false;
  out = v;
  return true;
}

int run_paper_command(int argc, char** argv) {
  using namespace cairn::sim;
  PaperPath path = PaperPath::kUShaped;
  long test = 1, runs = 1, seed = 1, frames = 2800;
  double descriptor_sigma = -1.0;
  const char* tum = nullptr;
  bool json = false;
  double project_rho = 0.0;
  bool remove_mirrored = true;
  bool persistent_body_points = false;
  long update_iterations = 1;
  double release_ratio = 0.0;
  bool have_path = false;
  for (int i = 0; i < argc; ++i) {
    const std::string_view a = argv[i];
    const bool has_value = i + 1 < argc;
    if (a == "--path" && has_value) {
      if (!parse_paper_path(argv[++i], path)) return usage("--path: expected u, s, lost or s+r");
      have_path = true;
    } else if (a == "--test" && has_value) {
      if (!parse_int(argv[++i], 1, 6, test)) return usage("--test: expected 1..6");
    } else if (a == "--runs" && has_value) {
      if (!parse_int(argv[++i], 1, 1000, runs)) return usage("--runs: expected 1..1000");
    } else if (a == "--seed" && has_value) {
      if (!parse_int(argv[++i], 0, 1L << 40, seed)) return usage("--seed: expected a non-negative integer");
    } else if (a == "--frames" && has_value) {
      if (!parse_int(argv[++i], 10, 100000, frames)) return usage("--frames: expected 10..100000");
    } else if (a == "--project-rho" && has_value) {
      project_rho = std::strtod(argv[++i], nullptr);
      if (!(project_rho >= 0.0 && project_rho <= 1.0)) return usage("--project-rho: expected a fraction of rho0 in [0, 1]");
    } else if (a == "--keep-mirrored") {
      remove_mirrored = false;
    } else if (a == "--persistent-body-points") {
      persistent_body_points = true;
    } else if (a == "--update-iterations" && has_value) {
      if (!parse_int(argv[++i], 1, 8, update_iterations)) return usage("--update-iterations: expected 1..8");
    } else if (a == "--release-ratio" && has_value) {
      release_ratio = std::strtod(argv[++i], nullptr);
      if (!(release_ratio >= 0.0 && release_ratio <= 1.0)) return usage("--release-ratio: expected a ratio in [0, 1]");
    } else if (a == "--descriptors" && has_value) {
      descriptor_sigma = std::atof(argv[++i]);
      if (!(descriptor_sigma >= 0.0)) return usage("--descriptors: expected a noise sigma >= 0");
    } else if (a == "--tum" && has_value) {
      tum = argv[++i];
    } else if (a == "--json") {
      json = true;
    } else {
      return usage(("unexpected argument '" + std::string(a) + "'").c_str());
    }
  }
  if (!have_path) return usage("--path is required");
  PaperRunOptions options;
  options.scene.frames = static_cast<int>(frames);
  options.project_rho_fraction = project_rho;
  options.remove_mirrored = remove_mirrored;
  options.persistent_body_points = persistent_body_points;
  options.update_iterations = static_cast<int>(update_iterations);
  options.release_sigma_ratio = release_ratio;
  if (descriptor_sigma >= 0.0) {
    options.descriptor_matching = true;
    options.scene.descriptor_sigma = descriptor_sigma;
  }
  double sum = 0.0, sum_sq = 0.0;
  int ok_runs = 0, failures = 0;
  for (long r = 0; r < runs; ++r) {
    const auto result = run_paper(path, static_cast<int>(test), static_cast<std::uint64_t>(seed + r), options);
    if (result.failed) {
      ++failures;
    } else {
      ++ok_runs;
      sum += result.mean_error;
      sum_sq += result.mean_error * result.mean_error;
    }
    if (json) {
      std::printf("{\"path\": \"%s\", \"test\": %ld, \"seed\": %ld, \"frames\": %d, \"mean_error\": %.6f, "
                  "\"failed\": %s, \"scale\": %.6f, \"rigid_bodies\": %d, \"id_to_xyz\": %llu, "
                  "\"final_inverse_depth\": %d, \"final_negative_rho\": %d, \"mean_landmarks\": %.2f, "
                  "\"mean_matched\": %.2f, \"nis_mean\": %.4f, \"rho_projections\": %d, \"covariance_repairs\": %llu, "
                  "\"mirrored_max\": %d, \"mirrored_frames\": %llu, \"mirrored_removed\": %llu, "
                  "\"covariance_min_pivot\": %.3g, \"seconds\": %.3f}\n",
                  std::string(name(path)).c_str(), test, seed + r, result.frames, result.mean_error,
                  result.failed ? "true" : "false", result.scale, result.rigid_bodies_created,
                  static_cast<unsigned long long>(result.id_to_xyz), result.final_inverse_depth,
                  result.final_negative_rho, result.mean_landmarks, result.mean_matched, result.nis_mean,
                  result.rho_projections, static_cast<unsigned long long>(result.covariance_repairs),
                  result.mirrored_max, static_cast<unsigned long long>(result.mirrored_frames),
                  static_cast<unsigned long long>(result.mirrored_removed),
                  result.covariance_min_pivot, result.seconds);
    } else {
      std::printf("%s test %ld seed %ld: mean error %.2f%s (scale %.3f, %d rigid bodies, %.1f s)\n",
                  std::string(name(path)).c_str(), test, seed + r, result.mean_error, result.failed ? " FAILED" : "",
                  result.scale, result.rigid_bodies_created, result.seconds);
    }
    std::fflush(stdout);
    if (tum != nullptr && r == 0) {
      std::ofstream f(tum);
      for (std::size_t k = 0; k < result.estimate.size(); ++k) {
        const auto& p = result.estimate[k];
        f << k / options.camera.fps << ' ' << p.x() << ' ' << p.y() << ' ' << p.z() << " 0 0 0 1\n";
      }
      if (!f) {
        std::fprintf(stderr, "cairn-sim: cannot write %s\n", tum);
        return 1;
      }
    }
  }
  if (!json) {
    const double mean = ok_runs > 0 ? sum / ok_runs : NAN;
    const double var = ok_runs > 1 ? (sum_sq - ok_runs * mean * mean) / (ok_runs - 1) : 0.0;
    std::printf("%s test %ld over %ld runs: mean %.2f, std %.2f, failures %.1f%%\n", std::string(name(path)).c_str(),
                test, runs, mean, std::sqrt(std::max(0.0, var)), 100.0 * failures / static_cast<double>(runs));
  }
  return 0;
}

bool parse_double(const char* text, double min, double max, double& out) {
  char* end = nullptr;
  const double v = std::strtod(text, &end);
  if (end == text || *end != '\0' || !(v >= min && v <= max)) return false;
  out = v;
  return true;
}

int run_rover_command(int argc, char** argv) {
  cairn::sim::RoverOptions o;
  o.progress = &std::cerr;
  bool have_out = false;
  std::string terrain = "mars-yard";
  double rock_density = -1.0;
  for (int i = 0; i < argc; ++i) {
    const std::string_view a = argv[i];
    const bool has_value = i + 1 < argc;
    long n = 0;
    if (a == "--out" && has_value) {
      o.out = argv[++i];
      have_out = true;
    } else if (a == "--seed" && has_value) {
      if (!parse_int(argv[++i], 0, 1L << 40, n)) return usage("--seed: expected a non-negative integer");
      o.seed = static_cast<std::uint64_t>(n);
    } else if (a == "--duration" && has_value) {
      if (!parse_double(argv[++i], 0.1, 36000.0, o.duration)) return usage("--duration: expected seconds in (0, 36000]");
    } else if (a == "--preset" && has_value) {
      o.preset = argv[++i];
    } else if (a == "--route" && has_value) {
      o.route_file = argv[++i];
    } else if (a == "--width" && has_value) {
      if (!parse_int(argv[++i], 64, 4096, n)) return usage("--width: expected 64..4096");
      o.width = static_cast<std::int32_t>(n);
    } else if (a == "--height" && has_value) {
      if (!parse_int(argv[++i], 48, 4096, n)) return usage("--height: expected 48..4096");
      o.height = static_cast<std::int32_t>(n);
    } else if (a == "--fps" && has_value) {
      if (!parse_double(argv[++i], 0.1, 120.0, o.fps)) return usage("--fps: expected 0.1..120");
    } else if (a == "--lens" && has_value) {
      o.lens = argv[++i];
    } else if (a == "--threads" && has_value) {
      if (!parse_int(argv[++i], 1, 64, n)) return usage("--threads: expected 1..64");
      o.threads = static_cast<int>(n);
    } else if (a == "--no-camera") {
      o.camera = false;
    } else if (a == "--rock-max-radius" && has_value) {
      if (!parse_double(argv[++i], 0.06, 2.0, o.scene.rock_max_radius)) {
        return usage("--rock-max-radius: expected metres in 0.06..2");
      }
    } else if (a == "--rock-density" && has_value) {
      if (!parse_double(argv[++i], 0.0, 5.0, rock_density)) return usage("--rock-density: expected 0..5 per m^2");
    } else if (a == "--speed" && has_value) {
      if (!parse_double(argv[++i], 0.05, 10.0, o.speed)) return usage("--speed: expected a cruise speed of 0.05..10 m/s");
    } else if (a == "--terrain" && has_value) {
      terrain = argv[++i];
    } else if (a == "--slip-episodes" && has_value) {
      if (!parse_int(argv[++i], 0, 100, n)) return usage("--slip-episodes: expected 0..100");
      o.slip_episode_count = static_cast<int>(n);
    } else {
      return usage(("unexpected argument '" + std::string(a) + "'").c_str());
    }
  }
  if (!have_out) return usage("rover: --out DIR is required");
  try {
    cairn::sim::apply_terrain(o, terrain);
    if (rock_density >= 0.0) o.scene.rock_density = rock_density;  // an explicit density wins over the terrain's
    const auto s = cairn::sim::generate_rover_recording(o);
    std::printf("cairn-sim rover: %s: %.1f s, %.1f m, %zu frames, %zu CAN frames, %zu rocks; rendered in %.1f s "
                "(%.1f frames/s), total %.1f s\n",
                o.out.string().c_str(), s.duration_s, s.distance_m, s.frames, s.can_frames, s.rocks, s.render_seconds,
                s.render_seconds > 0 ? s.frames / s.render_seconds : 0.0, s.total_seconds);
  } catch (const std::invalid_argument& e) {
    return usage(e.what());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "cairn-sim rover: %s\n", e.what());
    return 1;
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) return usage(nullptr);
  const std::string_view command = argv[1];
  if (command == "paper") return run_paper_command(argc - 2, argv + 2);
  if (command == "rover") return run_rover_command(argc - 2, argv + 2);
  if (command == "-h" || command == "--help") return usage(nullptr), 0;
  return usage(("unknown command '" + std::string(command) + "'").c_str());
}
