#pragma once
// `cairn-convert mrclam SRC_DIR ROBOT DST` and `cairn-convert victoria-park SRC_DIR DST` (docs/real-data.md): the
// real-data converters live in tools/mrclam (cairn_mrclam); this is their cairn-convert front end.
#include <ostream>

namespace cairn::convert {

// True when argv[1] names a real-data converter; then *status holds the exit status (0 ok, 1 failed, 2 usage).
[[nodiscard]] bool real_data_main(int argc, const char* const* argv, std::ostream& out, std::ostream& err,
                                  int* status);

}  // namespace cairn::convert
