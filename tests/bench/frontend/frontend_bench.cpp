// Times cairn's front end (pyramid, FAST-9 + Harris, bucketing, orientation, steered BRIEF) against OpenCV's
// cv::ORB on the same real images with the same feature budget, single-threaded, in the same run.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <ctime>
#include <cstdio>
#include <filesystem>
#include <cstdlib>
#include <memory>
#include <regex>
#include <string>
#include <vector>

#include <benchmark/benchmark.h>
#include <opencv2/core.hpp>
#include <opencv2/core/ocl.hpp>
#include <opencv2/features2d.hpp>
#include <opencv2/imgcodecs.hpp>

#include "cairn/bench/bench_report.hpp"
#include "cairn/test/run_command.hpp"
#include "cairn/vision/feature_extractor.hpp"

namespace {

namespace fs = std::filesystem;

// This machine is shared: wall time includes other processes' slices, so the figure of merit is the CPU time
// of this thread (CLOCK_THREAD_CPUTIME_ID), which is what one core spends on the work. Wall time is reported too.
double thread_cpu_ms() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) * 1e3 + static_cast<double>(ts.tv_nsec) * 1e-6;
}
double wall_ms() {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

constexpr int kBudget = 500;
constexpr int kRepetitions = 7;

fs::path shared_data_dir() {
  if (const char* env = std::getenv("CAIRN_SHARED_DIR")) return fs::path(env) / "data";
  return fs::path(CAIRN_SOURCE_DIR) / ".." / "shared" / "data";
}

std::vector<cv::Mat> load_pngs(const fs::path& dir, std::size_t max_frames) {
  std::vector<fs::path> files;
  if (!fs::is_directory(dir)) return {};
  for (const auto& e : fs::directory_iterator(dir)) {
    if (e.path().extension() == ".png") files.push_back(e.path());
  }
  std::sort(files.begin(), files.end());
  if (files.size() > max_frames) files.resize(max_frames);
  std::vector<cv::Mat> images;
  for (const auto& f : files) {
    cv::Mat m = cv::imread(f.string(), cv::IMREAD_GRAYSCALE);
    if (!m.empty()) images.push_back(m);
  }
  return images;
}

cairn::hal::ImageView view_of(const cv::Mat& m) {
  return {m.data, m.cols, m.rows, static_cast<std::int32_t>(m.step[0])};
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

struct Comparison {
  double ours_ms = 0.0;  // thread CPU time per frame
  double opencv_ms = 0.0;
  double ours_wall_ms = 0.0;
  double opencv_wall_ms = 0.0;
  double ours_features = 0.0;
  double opencv_features = 0.0;
};

Comparison compare(const std::vector<cv::Mat>& images) {
  cairn::vision::ExtractorConfig cfg;
  cfg.max_width = images.front().cols;
  cfg.max_height = images.front().rows;
  cfg.max_features = kBudget;
  cairn::vision::FeatureExtractor ours;
  if (!cairn::ok(ours.init(cfg))) {
    std::fprintf(stderr, "frontend bench: extractor init failed for %dx%d\n", cfg.max_width, cfg.max_height);
    std::exit(1);
  }
  auto frame = std::make_unique<cairn::vision::FeatureFrame>();
  cv::Ptr<cv::ORB> orb = cv::ORB::create(kBudget);
  std::vector<cv::KeyPoint> keypoints;
  cv::Mat descriptors;

  std::vector<double> ours_ms;
  std::vector<double> opencv_ms;
  std::vector<double> ours_wall;
  std::vector<double> opencv_wall;
  double ours_features = 0.0;
  double opencv_features = 0.0;
  // Warm-up pass for both (page faults, caches, OpenCV's lazy initialisation).
  for (const auto& img : images) {
    (void)ours.extract(view_of(img), *frame);
    orb->detectAndCompute(img, cv::noArray(), keypoints, descriptors);
  }
  for (int rep = 0; rep < kRepetitions; ++rep) {
    long ours_count = 0;
    const double w0 = wall_ms();
    const double c0 = thread_cpu_ms();
    for (const auto& img : images) {
      if (cairn::ok(ours.extract(view_of(img), *frame))) ours_count += frame->count;
    }
    const double c1 = thread_cpu_ms();
    const double w1 = wall_ms();
    long cv_count = 0;
    for (const auto& img : images) {
      orb->detectAndCompute(img, cv::noArray(), keypoints, descriptors);
      cv_count += static_cast<long>(keypoints.size());
    }
    const double c2 = thread_cpu_ms();
    const double w2 = wall_ms();
    const double n = static_cast<double>(images.size());
    ours_ms.push_back((c1 - c0) / n);
    opencv_ms.push_back((c2 - c1) / n);
    ours_wall.push_back((w1 - w0) / n);
    opencv_wall.push_back((w2 - w1) / n);
    ours_features = static_cast<double>(ours_count) / n;
    opencv_features = static_cast<double>(cv_count) / n;
  }
  return {median(ours_ms), median(opencv_ms), median(ours_wall), median(opencv_wall), ours_features, opencv_features};
}

// ---- Stage timings (Google Benchmark), on the first EuRoC frame ----
std::vector<cv::Mat> g_euroc;

void BM_Pyramid(benchmark::State& state) {
  cairn::vision::ImagePyramid pyramid;
  if (!cairn::ok(pyramid.init(752, 480, 4))) state.SkipWithError("init");
  for (auto _ : state) benchmark::DoNotOptimize(pyramid.build(view_of(g_euroc.front())));
}
void BM_FastLevel0(benchmark::State& state) {
  cairn::vision::FastDetector fast;
  if (!cairn::ok(fast.init(752))) state.SkipWithError("init");
  std::vector<cairn::vision::Corner> corners(8192);
  std::uint64_t overflow = 0;
  for (auto _ : state) benchmark::DoNotOptimize(fast.detect(view_of(g_euroc.front()), 20, 16, corners, overflow));
}
void BM_Extract(benchmark::State& state) {
  cairn::vision::FeatureExtractor fx;
  if (!cairn::ok(fx.init(cairn::vision::ExtractorConfig{}))) state.SkipWithError("init");
  auto frame = std::make_unique<cairn::vision::FeatureFrame>();
  for (auto _ : state) benchmark::DoNotOptimize(fx.extract(view_of(g_euroc.front()), *frame));
}
void BM_OpenCvOrb(benchmark::State& state) {
  cv::Ptr<cv::ORB> orb = cv::ORB::create(kBudget);
  std::vector<cv::KeyPoint> keypoints;
  cv::Mat descriptors;
  for (auto _ : state) orb->detectAndCompute(g_euroc.front(), cv::noArray(), keypoints, descriptors);
}
BENCHMARK(BM_Pyramid)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_FastLevel0)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Extract)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_OpenCvOrb)->Unit(benchmark::kMicrosecond);

#ifdef CAIRN_SLAM
// The accuracy side of the KITTI figures: the ground chain the integration test runs (cairn-convert, then
// cairn-slam camera-only, then cairn-eval with a Sim3 alignment), on the same 160 frames.
struct KittiTrack {
  bool ok = false;
  double ate_pct = 0.0;
  double ate_m = 0.0;
  double path_m = 0.0;
  double frames = 0.0;
  double frames_tracked = 0.0;
};

KittiTrack track_kitti(const fs::path& src) {
  KittiTrack k;
  const fs::path work = fs::temp_directory_path() / "cairn-bench-frontend";
  const fs::path rec = work / "kitti07";
  const fs::path est = work / "kitti07.tum";
  std::error_code ec;
  fs::remove_all(work, ec);
  fs::create_directories(work, ec);
  if (cairn::test::run_command(std::string(CAIRN_CONVERT) + " kitti " + src.string() + " " + rec.string() +
                               " --quiet 2>&1").exit_code != 0) {
    return k;
  }
  const cairn::test::CommandResult slam_run = cairn::test::run_command(
      std::string(CAIRN_SLAM) + " --recording " + rec.string() + " --out " + est.string() + " --json --quiet 2>&1");
  if (slam_run.exit_code != 0) return k;
  const cairn::test::CommandResult eval_run =
      cairn::test::run_command(std::string(CAIRN_EVAL) + " --gt " + (rec / "groundtruth.tum").string() + " --est " +
                               est.string() + " --align sim3 --max-dt 0.05 --json 2>&1");
  if (eval_run.exit_code != 0) return k;
  const std::string& slam = slam_run.output;
  const std::string& eval = eval_run.output;
  using cairn::test::json_number;
  k.frames = json_number(slam, "frames");
  k.frames_tracked = json_number(slam, "frames_tracked");
  k.ate_pct = json_number(eval, "ate_pct_of_length");
  k.ate_m = json_number(eval, "ate_rmse_m");
  k.path_m = json_number(eval, "path_length_m");
  k.ok = std::isfinite(k.ate_pct) && std::isfinite(k.frames_tracked);
  fs::remove_all(work, ec);
  return k;
}
#endif

}  // namespace

int main(int argc, char** argv) {
  cairn::bench::BenchReport report("frontend", argc, argv);
  cv::setNumThreads(1);
  cv::ocl::setUseOpenCL(false);
  const fs::path data = shared_data_dir();
  g_euroc = load_pngs(data / "euroc-v1_01-micro" / "mav0" / "cam0" / "data", 95);
  if (g_euroc.empty()) {
    std::fprintf(stderr, "frontend bench: EuRoC frames absent under %s; nothing to compare\n", data.c_str());
    report.metric_null("ms_per_frame");
    report.metric_null("opencv_orb_ms_per_frame");
    report.metric_null("ratio_vs_opencv");
    return report.write() ? 0 : 1;
  }
  std::printf("frontend bench: one thread, budget %d features, median of %d passes, thread CPU time (wall)\n",
              kBudget, kRepetitions);
  const Comparison euroc = compare(g_euroc);
  std::printf("  EuRoC cam0 752x480, %zu frames: ours %.3f ms/frame (wall %.3f, %.0f features)  |  OpenCV ORB %.3f "
              "ms/frame (wall %.3f, %.0f features)  |  ratio ours/OpenCV %.3f  |  target <= 5 ms and ratio < 1\n",
              g_euroc.size(), euroc.ours_ms, euroc.ours_wall_ms, euroc.ours_features, euroc.opencv_ms,
              euroc.opencv_wall_ms, euroc.opencv_features, euroc.ours_ms / euroc.opencv_ms);
  report.metric("ms_per_frame", euroc.ours_ms);
  report.metric("opencv_orb_ms_per_frame", euroc.opencv_ms);
  report.metric("ratio_vs_opencv", euroc.ours_ms / euroc.opencv_ms);
  report.metric("wall_ms_per_frame", euroc.ours_wall_ms);
  report.metric("opencv_orb_wall_ms_per_frame", euroc.opencv_wall_ms);
  report.metric("features_per_frame", euroc.ours_features);
  report.metric("opencv_orb_features_per_frame", euroc.opencv_features);
  report.row({{"dataset", "euroc-v1_01-cam0"}, {"frames", g_euroc.size()}, {"ours_ms", euroc.ours_ms},
              {"opencv_orb_ms", euroc.opencv_ms}, {"ours_features", euroc.ours_features},
              {"opencv_orb_features", euroc.opencv_features}});

  const std::vector<cv::Mat> kitti = load_pngs(data / "kitti-07-first160" / "image_0", 160);
  if (kitti.empty()) {
    std::printf("  KITTI 07 frames absent: skipped\n");
  } else {
    const Comparison k = compare(kitti);
    std::printf("  KITTI 07 1226x370, %zu frames: ours %.3f ms/frame (wall %.3f, %.0f features)  |  OpenCV ORB %.3f "
                "ms/frame (wall %.3f, %.0f features)  |  ratio ours/OpenCV %.3f\n",
                kitti.size(), k.ours_ms, k.ours_wall_ms, k.ours_features, k.opencv_ms, k.opencv_wall_ms,
                k.opencv_features, k.ours_ms / k.opencv_ms);
    report.metric("kitti07_ms_per_frame", k.ours_ms);
    report.metric("kitti07_opencv_orb_ms_per_frame", k.opencv_ms);
    report.metric("kitti07_ratio_vs_opencv", k.ours_ms / k.opencv_ms);
    report.row({{"dataset", "kitti-07-image_0"}, {"frames", kitti.size()}, {"ours_ms", k.ours_ms},
                {"opencv_orb_ms", k.opencv_ms}, {"ours_features", k.ours_features},
                {"opencv_orb_features", k.opencv_features}});
#ifdef CAIRN_SLAM
    const KittiTrack t = track_kitti(data / "kitti-07-first160");
    if (t.ok) {
      std::printf("  KITTI 07 tracked by cairn-slam (camera only, Sim3-aligned): %.0f of %.0f frames, ATE %.3f m = "
                  "%.2f %% of %.1f m  |  target <= 2 %% (goal 1 %%)\n",
                  t.frames_tracked, t.frames, t.ate_m, t.ate_pct, t.path_m);
      report.metric("kitti07_ate_pct", t.ate_pct);
      report.metric("kitti07_frames_tracked", t.frames_tracked);
    } else {
      std::printf("  KITTI 07 tracking: cairn-convert, cairn-slam or cairn-eval failed; no accuracy figures\n");
      report.metric_null("kitti07_ate_pct");
      report.metric_null("kitti07_frames_tracked");
    }
#else
    std::printf("  KITTI 07 tracking: cairn-slam not built (needs yaml-cpp); no accuracy figures\n");
    report.metric_null("kitti07_ate_pct");
    report.metric_null("kitti07_frames_tracked");
#endif
  }

  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return report.write() ? 0 : 1;
}
