// hmd::core: the hash against published test vectors, the progress reporter's lines in each mode,
// and checked assertions.
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <string>
#include <thread>
#include <vector>

#include "hmd/core/check.hpp"
#include "hmd/core/hash.hpp"
#include "hmd/core/lazy_array.hpp"
#include "hmd/core/output.hpp"
#include "hmd/core/progress.hpp"
#include "hmd/core/text.hpp"

namespace hmd::core {
namespace {

TEST(Hash, Fnv1aMatchesThePublishedVectors) {
  // The FNV-1a 64-bit test vectors of Fowler, Noll and Vo.
  EXPECT_EQ(fnv1a(""), 0xcbf29ce484222325ull);
  EXPECT_EQ(fnv1a("a"), 0xaf63dc4c8601ec8cull);
  EXPECT_EQ(fnv1a("foobar"), 0x85944171f73967e8ull);
  // A stream hashed in pieces is the whole's hash.
  EXPECT_EQ(fnv1a("bar", fnv1a("foo")), fnv1a("foobar"));
  static_assert(fnv1a("a") == 0xaf63dc4c8601ec8cull);  // usable at compile time
}

TEST(LazyArray, EachElementIsSolvedOnceWhateverTheThreadsAsking) {
  // Four threads ask for every element of 2000, in different orders, each solve slow enough to
  // overlap: every element is solved exactly once and every reader sees its value.
  constexpr int kSize = 2000;
  const hmd::core::LazyArray<int> lazy(kSize);
  std::atomic<int> solves{0};
  std::vector<std::thread> threads;
  std::atomic<bool> all_right{true};
  for (int t = 0; t < 4; ++t)
    threads.emplace_back([&, t] {
      for (int k = 0; k < kSize; ++k) {
        const int i = t % 2 == 0 ? k : kSize - 1 - k;
        const int v = lazy.get(static_cast<std::size_t>(i), [&](std::size_t j) {
          ++solves;
          std::this_thread::sleep_for(std::chrono::microseconds(j % 7 == 0 ? 50 : 0));
          return 3 * static_cast<int>(j) + 1;
        });
        if (v != 3 * i + 1) all_right = false;
      }
    });
  for (std::thread& t : threads) t.join();
  EXPECT_TRUE(all_right);
  EXPECT_EQ(solves.load(), kSize);
  EXPECT_TRUE(hmd::core::LazyArray<double>().empty());
}

TEST(Progress, TheLineHasTheCountTheRateAndTheEta) {
  EXPECT_EQ(progress_line("rendering", "rows", 16, 480, 0.0), "rendering: 16/480 rows");
  // 464 rows left at 2 a second: 232 s.
  EXPECT_EQ(progress_line("rendering", "rows", 16, 480, 2.0), "rendering: 16/480 rows, 2.00 rows/s, ETA 3:52");
  EXPECT_EQ(progress_line("eval gaze", "targets", 30, 30, 4.0), "eval gaze: 30/30 targets, 4.00 targets/s, ETA 0:00");
}

/// What a reporter in `mode` writes for `updates` of 10 items, in quick succession.
std::string written(Progress::Mode mode, int updates) {
  std::FILE* f = std::tmpfile();
  {
    Progress p("job", "items", mode, f);
    for (int k = 1; k <= updates; ++k) p.update(k, 10);
  }
  std::rewind(f);
  std::string out;
  for (int c; (c = std::fgetc(f)) != EOF;) out += static_cast<char>(c);
  std::fclose(f);
  return out;
}

TEST(Progress, EachModeWritesWhatItShould) {
  EXPECT_EQ(written(Progress::Mode::kQuiet, 10), "");
  // A log gets a line every 10 s and one at the end: here only the end.
  const std::string log = written(Progress::Mode::kLog, 10);
  EXPECT_EQ(log.rfind("job: 10/10 items", 0), 0u) << log;
  EXPECT_EQ(log.find('\r'), std::string::npos);
  EXPECT_EQ(log.back(), '\n');
  EXPECT_EQ(log.find('\n'), log.size() - 1);  // one line
  EXPECT_EQ(written(Progress::Mode::kLog, 4), "");  // unfinished and under 10 s: nothing yet
  // A terminal gets a live line redrawn in place, ended when the job ends, finished or not.
  const std::string live = written(Progress::Mode::kTerminal, 4);
  EXPECT_EQ(live.rfind("\rjob: 1/10 items", 0), 0u) << live;
  EXPECT_EQ(live.back(), '\n');
  const std::string done = written(Progress::Mode::kTerminal, 10);
  EXPECT_NE(done.find("\rjob: 10/10 items"), std::string::npos) << done;
  EXPECT_EQ(done.find('\n'), done.size() - 1);
}

TEST(Progress, ALogHearsFromALongJobEvenWhileNoItemFinishes) {
  std::FILE* f = std::tmpfile();
  {
    Progress p("capture all", "sets", Progress::Mode::kLog, f, 0.05);
    p.update(1, 8);
    std::this_thread::sleep_for(std::chrono::milliseconds(300));  // no update for 6 periods
  }
  std::rewind(f);
  std::string out;
  for (int c; (c = std::fgetc(f)) != EOF;) out += static_cast<char>(c);
  std::fclose(f);
  // The first update comes before the first period ends; then one line a period at least 3 times.
  const auto lines = std::count(out.begin(), out.end(), '\n');
  EXPECT_GE(lines, 3) << out;
  EXPECT_LE(lines, 7) << out;
  EXPECT_EQ(out.rfind("capture all: 1/8 sets, ", 0), 0u) << out;
  EXPECT_NE(out.find("elapsed\n"), std::string::npos) << out;
}

TEST(Text, TyposFindTheirNameAndOtherWordsNone) {
  const std::vector<std::string> commands = {"render", "labels", "track", "lens-mask", "calibrate", "capture"};
  EXPECT_EQ(nearest_name("rendr", commands), "render");      // one deletion
  EXPECT_EQ(nearest_name("calbirate", commands), "calibrate");  // a swap: two edits
  EXPECT_EQ(nearest_name("captur", commands), "capture");
  EXPECT_EQ(nearest_name("pipeline", commands), "");  // nothing near
  EXPECT_EQ(nearest_name("--spo", {"--spp", "--seed", "--set"}), "--spp");
  EXPECT_EQ(nearest_name("x", {}), "");
}

TEST(Text, PrintableTextIsValidUtf8WithoutControls) {
  EXPECT_TRUE(is_printable_text("pupil 4.00 mm, ε_Pos 0.8 px, 12 µm, 😀"));
  EXPECT_TRUE(is_printable_text(""));
  EXPECT_FALSE(is_printable_text("\x1b[31mred"));       // ANSI colour
  EXPECT_FALSE(is_printable_text("\x1b]0;title\x07"));  // OSC window title
  EXPECT_FALSE(is_printable_text("two\nlines"));
  EXPECT_FALSE(is_printable_text("del\x7f"));
  EXPECT_FALSE(is_printable_text("\xc2\x9b"));          // U+009B, the C1 control sequence introducer
  EXPECT_FALSE(is_printable_text("\xff"));              // not UTF-8
  EXPECT_FALSE(is_printable_text("\xc0\xaf"));          // an overlong "/"
  EXPECT_FALSE(is_printable_text("\xed\xa0\x80"));      // a UTF-16 surrogate
  EXPECT_FALSE(is_printable_text("\xe2\x82"));          // cut short
}

TEST(Text, MessagesBecomeOneLine) {
  EXPECT_EQ(one_line("libpng error: IHDR: CRC error\n  cannot read\r\n\n"), "libpng error: IHDR: CRC error; cannot read");
  EXPECT_EQ(one_line("one line"), "one line");
  EXPECT_EQ(one_line(""), "");
}

TEST(Paths, FilesNameOtherFilesRelativeToThemselves) {
  EXPECT_EQ(path_from_file("/data/run/right/gaze.lut", "/data/run/pipeline.json"), "right/gaze.lut");
  EXPECT_EQ(path_from_file("/data/scenes/h.json", "/data/run/right/report.json"), "../../scenes/h.json");
  EXPECT_EQ(path_from_file("/data/run/x/../y/f.png", "/data/run/labels.json"), "y/f.png");
  EXPECT_EQ(path_from_file("", "/data/run/labels.json"), "");
  // A relative path is from the working directory; what is recorded reads back to the same file.
  const std::string recorded = path_from_file("scenes/h.json", "out/run/labels.json");
  EXPECT_EQ(recorded, "../../scenes/h.json");
  EXPECT_EQ(resolve_from_file(recorded, "out/run/labels.json"), "scenes/h.json");
  EXPECT_EQ(resolve_from_file("/abs/h.json", "out/run/labels.json"), "/abs/h.json");
  nlohmann::json doc = {{"scene_file", "/d/s.json"},
                        {"views", {{{"image", "/d/run/v0.png"}, {"rms_px", 0.1}}}},
                        {"name", "/d/not_a_path_key"},
                        {"truth", {{"eye_center_mm", {1, 2, 3}}}}};
  record_paths_from_file(doc, "/d/run/camera.json");
  EXPECT_EQ(doc["scene_file"], "../s.json");
  EXPECT_EQ(doc["views"][0]["image"], "v0.png");
  EXPECT_EQ(doc["name"], "/d/not_a_path_key");  // not a path's key: untouched
  EXPECT_EQ(doc["truth"]["eye_center_mm"][2], 3);
}

TEST(Check, AFailedCheckNamesTheFileTheLineAndTheCondition) {
  try {
    HMD_CHECK(1 + 1 == 3, "arithmetic");
    FAIL() << "no throw";
  } catch (const CheckFailure& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("core_test.cpp:"), std::string::npos) << what;
    EXPECT_NE(what.find(": check failed: 1 + 1 == 3 (arithmetic)"), std::string::npos) << what;
  }
  EXPECT_NO_THROW(HMD_CHECK(2 + 2 == 4, "arithmetic"));
  Progress p("job", "items", Progress::Mode::kQuiet, stderr);
  EXPECT_THROW(p.update(11, 10), CheckFailure);  // more done than there are
}

}  // namespace
}  // namespace hmd::core
