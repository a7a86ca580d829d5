#pragma once
// Dataset converters into the cairn recording format (docs/recording-format.md). Tools only: they allocate
// and throw std::runtime_error with the file and what was expected.
#include <cstddef>
#include <filesystem>
#include <ostream>
#include <string>

namespace cairn::convert {

struct ConvertOptions {
  std::size_t max_frames = 0;       // 0: every frame
  std::ostream* progress = nullptr;  // progress and a summary; nullptr: silent
  std::filesystem::path dbc;        // the rover DBC used to encode CAN (EuRoC IMU); empty: config/rover.dbc
  double fps = 0.0;                 // frame rate of a source that gives none (VAMR); 0: the converter's default
};

struct ConvertSummary {
  std::size_t frames = 0;
  std::size_t poses = 0;
  std::size_t can_frames = 0;
};

// EuRoC ASL folder: mav0/cam0/{data.csv,data/*.png,sensor.yaml}, mav0/imu0/data.csv, and ground truth from
// groundtruth_tum.txt (TUM, seconds) or mav0/state_groundtruth_estimate0/data.csv (ns, p, q_wxyz).
ConvertSummary convert_euroc(const std::filesystem::path& src, const std::filesystem::path& dst,
                             const ConvertOptions& options);

// KITTI odometry sequence: image_0/NNNNNN.png, times.txt, K.txt or calib.txt (P0), poses.txt (optional).
ConvertSummary convert_kitti(const std::filesystem::path& src, const std::filesystem::path& dst,
                             const ConvertOptions& options);

// VAMR exercise-1 sequence: images/img_NNNN.jpg, K.txt, D.txt (radial terms on pixel offsets), poses.txt
// (T_camera_world as axis-angle + translation per frame). Frame times are index / fps (default 30). Every text
// input is checked before anything is written; a bad JPEG removes what was written, so no partial directory
// holds a recording.yaml.
ConvertSummary convert_vamr(const std::filesystem::path& src, const std::filesystem::path& dst,
                            const ConvertOptions& options);

// The command line: `cairn-convert euroc|kitti|vamr SRC DST [--max-frames N] [--dbc PATH] [--fps F] [--quiet]`.
// Returns the exit status (0 ok, 1 conversion failed, 2 usage).
int convert_main(int argc, const char* const* argv, std::ostream& out, std::ostream& err);

}  // namespace cairn::convert
