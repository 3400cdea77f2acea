// `physface bench --suite ... --quick` as CI runs it: it finishes and writes its files. Never a speed
// threshold (the figures belong in docs/benchmarks.md, measured by the bench itself).
#include <gtest/gtest.h>

#include <thread>

#include "support/cli.h"

#include <algorithm>
#include <array>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace {

namespace fs = std::filesystem;

using physface::test::CliRun;
constexpr auto run = physface::test::run_physface;

std::string fresh_dir(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / "physface_bench_suites_test" / name;
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir.string();
}

std::string read(const std::string& path) {
  std::ifstream f(path);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

int csv_rows(const std::string& path) {
  int n = 0;
  for (char c : read(path)) n += c == '\n';
  return n - 1;  // minus the header
}

TEST(BenchSuites, ScalingQuickWritesItsTableForEverySizeAndBothThreadCounts) {
  const std::string dir = fresh_dir("scaling");
  const CliRun r = run("bench --suite scaling --quick -o " + dir);
  ASSERT_EQ(r.code, 0) << r.output;
  ASSERT_TRUE(fs::exists(dir + "/scaling.csv"));
  ASSERT_TRUE(fs::exists(dir + "/scaling.md"));
  // refine 0..2: one thread on each CPU (this machine has two), then two threads
  const bool two_cpus = std::thread::hardware_concurrency() >= 2;
  EXPECT_EQ(csv_rows(dir + "/scaling.csv"), 3 * (two_cpus ? 3 : 2));
  const std::string md = read(dir + "/scaling.md");
  EXPECT_NE(md.find("| 1 (CPU 0"), std::string::npos) << md;
  if (two_cpus) {
    EXPECT_NE(md.find("| 1 (CPU 1"), std::string::npos) << md;
    EXPECT_NE(md.find(", faster) |"), std::string::npos) << md;
    // refine 2 runs the parallel layout: its two-thread rate against both CPUs' rates summed
    const std::size_t at = md.find("of the two CPUs' one-thread rates summed (");
    ASSERT_NE(at, std::string::npos) << md;
    const std::size_t num = md.rfind(", ", at) + 2;
    EXPECT_GT(std::stod(md.substr(num, at - num)), 0.0) << md.substr(num, at - num);
  }
  EXPECT_NE(md.find("ns per spring evaluation"), std::string::npos);
  EXPECT_NE(md.find("bit-identical"), std::string::npos) << md;
  if (std::system("command -v gnuplot > /dev/null 2>&1") == 0) {  // scripts/setup installs it
    EXPECT_GT(fs::file_size(dir + "/scaling.png"), 10000u);
    EXPECT_NE(md.find("![scaling](scaling.png)"), std::string::npos);
  }
  EXPECT_EQ(md.find("DIFFERENT"), std::string::npos) << md;
}

TEST(BenchSuites, PeersQuickWritesTheBaselinesAndFloatVsDouble) {
  const std::string dir = fresh_dir("peers");
  const CliRun r = run("bench --suite peers --quick -o " + dir);
  ASSERT_EQ(r.code, 0) << r.output;
  for (const char* f : {"peers.csv", "peers.md", "precision.csv"}) EXPECT_TRUE(fs::exists(dir + "/" + f)) << f;
  const std::string md = read(dir + "/peers.md");
  EXPECT_NE(md.find("plain reference rk2"), std::string::npos) << md;
  EXPECT_NE(md.find("Bullet"), std::string::npos) << md;  // a row, or the reason it is skipped
  EXPECT_NE(md.find("float"), std::string::npos) << md;
  EXPECT_EQ(md.find("non-finite"), std::string::npos) << md;
  EXPECT_EQ(csv_rows(dir + "/precision.csv"), 2 * 2);  // two lattices, float and double
  // two threads against the faster CPU's one thread (each CPU measured alone)
  EXPECT_NE(md.find("x the faster CPU's one thread"), std::string::npos) << md;
  if (std::thread::hardware_concurrency() >= 2) {
    EXPECT_NE(md.find("(the other CPU)"), std::string::npos) << md;
    EXPECT_NE(md.find(" of both CPUs' one-thread rates summed"), std::string::npos) << md;
  }
}

TEST(BenchSuites, ExtremeQuickTabulatesEveryCaseWithoutNaN) {
  const std::string dir = fresh_dir("extreme");
  const CliRun r = run("bench --suite extreme --quick -o " + dir);
  ASSERT_EQ(r.code, 0) << r.output;
  ASSERT_TRUE(fs::exists(dir + "/extreme.md"));
  EXPECT_EQ(csv_rows(dir + "/extreme.csv"), 5 * 2);  // five cases, RK2 and implicit Euler
  const std::string md = read(dir + "/extreme.md");
  EXPECT_EQ(md.find("NaN!"), std::string::npos) << md;
  EXPECT_NE(md.find("watchdog stop"), std::string::npos) << md;
}

TEST(BenchSuites, AllQuickRunsEverySuiteInOneProcessAndWritesEveryFile) {
  const std::string dir = fresh_dir("all");
  const CliRun r = run("bench --suite all --quick --no-render --scenes lattice -o " + dir);
  ASSERT_EQ(r.code, 0) << r.output;
  for (const char* f : {"work_precision.csv", "stability.csv", "stability_refined.csv", "extreme.csv", "scaling.csv", "peers.csv", "precision.csv",
                        "equilibrium.csv", "results.md", "results.json"})
    EXPECT_TRUE(fs::exists(dir + "/" + f)) << f;
  // summary.md: what ran and on what, then every suite's tables in one document
  const std::string summary = read(dir + "/summary.md");
  EXPECT_NE(summary.find("# physface bench --suite all --quick"), std::string::npos) << summary.substr(0, 400);
  EXPECT_NE(summary.find("hardware threads); force kernels "), std::string::npos) << summary.substr(0, 400);
  for (const char* heading : {"## Work-precision", "## Stability map", "## Extreme cases", "## Scaling", "## Peers", "## Facial analysis",
                              "## Solver speed", "## Static equilibrium against the dynamic settle"})
    EXPECT_NE(summary.find(heading), std::string::npos) << heading;
  // the plots (scripts/setup installs gnuplot): work-precision with every point's dt, the stability map
  if (std::system("command -v gnuplot > /dev/null 2>&1") == 0) {
    for (const char* f : {"work_precision.png", "stability.png", "equilibrium.png"}) EXPECT_GT(fs::file_size(dir + "/" + f), 10000u) << f;
    EXPECT_NE(read(dir + "/work_precision.gp").find("sprintf('%g', $3)) with labels"), std::string::npos);
    EXPECT_NE(read(dir + "/stability.md").find("![stability map](stability.png)"), std::string::npos);
    // the scripts name their data and PNG relative to their directory: they run again from there
    // after the staging directory they were made in has been moved into place
    EXPECT_NE(read(dir + "/scaling.gp").find("set output 'scaling.png'"), std::string::npos);
    EXPECT_NE(read(dir + "/stability.gp").find("'stability.csv' using"), std::string::npos);
    fs::remove(dir + "/scaling.png");
    EXPECT_EQ(std::system(("cd '" + dir + "' && gnuplot scaling.gp 2>/dev/null").c_str()), 0);
    EXPECT_TRUE(fs::exists(dir + "/scaling.png"));
  }
  // the refined faces step below their measured explicit limit (refine 0 and 1 in --quick)
  std::ifstream refined(dir + "/stability_refined.csv");
  std::string line;
  std::getline(refined, line);  // header
  int rows = 0;
  while (std::getline(refined, line)) {
    ++rows;
    const double margin = std::stod(line.substr(line.rfind(',') + 1));
    EXPECT_GT(margin, 1.2) << line;
  }
  EXPECT_EQ(rows, 2);
}

// -o DIR is checked before anything runs (a full suite takes minutes), DIR appears only when the
// run has finished (staged next to it, then moved in), and a missing DIR is created
TEST(BenchSuites, OutputDirectoryIsCheckedFirstAndWrittenOnlyWhenTheRunEnds) {
  const std::string parent = fresh_dir("output");
  const std::string file = parent + "/a_file";
  std::ofstream(file) << "x";
  const std::string cases[][2] = {
      {"/proc/physface_bench_test", "cannot create a staging directory"},  // unwritable, also for root
      {file, "exists and is not a directory"},
      {parent + "/missing/dir", "does not exist"},
  };
  for (const auto& [path, message] : cases) {
    const CliRun r = run("bench --suite scaling --quick -o " + path);
    EXPECT_EQ(r.code, 2) << r.output;
    EXPECT_NE(r.output.find(path + ": "), std::string::npos) << r.output;
    EXPECT_NE(r.output.find(message), std::string::npos) << r.output;
    EXPECT_EQ(std::count(r.output.begin(), r.output.end(), '\n'), 1) << r.output;  // nothing ran
  }
  const std::string out = parent + "/new";  // does not exist yet
  const CliRun r = run("bench --suite extreme --quick -o " + out);
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_TRUE(fs::exists(out + "/extreme.csv"));
  EXPECT_TRUE(fs::exists(out + "/extreme.md"));
  for (const auto& e : fs::directory_iterator(parent))  // no staging directory or temporary file left
    EXPECT_TRUE(e.path().filename() == "a_file" || e.path().filename() == "new") << e.path();
}

TEST(BenchSuites, UnknownSuiteIsAUsageErrorOnOneLine) {
  const CliRun r = run("bench --suite fastest -o " + fresh_dir("bad"));
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("--suite 'fastest'"), std::string::npos) << r.output;
  EXPECT_EQ(std::count(r.output.begin(), r.output.end(), '\n'), 1) << r.output;
  EXPECT_EQ(run("bench --suite scaling").code, 2);  // needs -o
}

}  // namespace
