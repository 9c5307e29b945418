// Native OMPL RRTConnect on a Tandem scene's obstacles, for the comparison of
// experiments/bench/ompl-compare.sh (which builds and runs this; see its header).
//
//   rrtconnect [--seeds N] [--time-limit S] [--resolution M] BOXES.json
//
// BOXES.json is the output of the Rust example `obstacle_boxes` (crates/tandem-planner/
// examples/obstacle_boxes.rs): the workspace bounds, every obstacle part's world AABB at
// session time 0, and the object's start, goal and local bounds. "-" reads stdin. The JSON is
// read by the small parser below (numbers, strings without escapes beyond \" \\ \/, arrays,
// objects, true/false/null), enough for that output.
//
// The problem: the object as a TRANSLATING axis-aligned box (no rotation; Tandem plans in
// SE(3)). State space RealVectorStateSpace(3), a state being the object's position, bounded
// by the workspace shrunk by the object's extents (so the box stays inside the workspace).
// State validity is exact for boxes: the object's box at the state must not overlap any
// obstacle part's AABB with positive volume -- touching (a shared face, edge or corner) is
// NOT a collision, as in Tandem's box-against-box test (aabb_overlap_strict). A part that is
// not exactly its AABB (the example flags `aabb_exact`) is tested by its AABB: conservative.
// Motions are checked by OMPL's default DiscreteMotionValidator, with the longest valid
// segment fraction set to RESOLUTION / maximum extent (RESOLUTION = 0.01 m by default), so
// that states along a motion are checked about every centimetre; the fraction used is
// printed. Planner: og::RRTConnect with its default range (0.2 x maximum extent, OMPL's
// SelfConfig), no path simplification.
//
// Seeds: OMPL's seed (ompl::RNG::setSeed) seeds the generator of every RNG's seed, and is
// honoured only before the first RNG is created; later calls only log "Random number
// generation already started". So every seed (1..=N, default 30) is planned in a child
// process forked before any OMPL object exists: setSeed(seed), then the setup is built, set
// up (ss.setup(), timed separately) and solved with a time limit (default 10 s). The solve
// time is ss.getLastPlanComputationTime(). Only exact solutions count as solved; the median
// and mean are over the solved seeds.
//
// Output: one line per seed (status, solve ms, setup ms, path states, path length), then the
// number of exact solutions and the median and mean solve time (and setup + solve) in ms.

#include <ompl/config.h>
#include <ompl/base/spaces/RealVectorStateSpace.h>
#include <ompl/geometric/SimpleSetup.h>
#include <ompl/geometric/planners/rrt/RRTConnect.h>
#include <ompl/util/Console.h>
#include <ompl/util/RandomNumbers.h>

#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iostream>
#include <iterator>
#include <memory>
#include <numeric>
#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace ob = ompl::base;
namespace og = ompl::geometric;

// ---------------------------------------------------------------- a minimal JSON reader

struct Json {
  enum Kind { Null, Bool, Num, Str, Arr, Obj } kind = Null;
  bool b = false;
  double num = 0.0;
  std::string str;
  std::vector<Json> arr;
  std::vector<std::pair<std::string, Json>> obj;

  const Json &operator[](const std::string &key) const {
    if (kind != Obj) throw std::runtime_error("not an object, looking for '" + key + "'");
    for (const auto &kv : obj)
      if (kv.first == key) return kv.second;
    throw std::runtime_error("missing key '" + key + "'");
  }
  bool has(const std::string &key) const {
    return kind == Obj && std::any_of(obj.begin(), obj.end(),
                                      [&](const auto &kv) { return kv.first == key; });
  }
  double number() const {
    if (kind != Num) throw std::runtime_error("not a number");
    return num;
  }
  std::array<double, 3> vec3() const {
    if (kind != Arr || arr.size() != 3) throw std::runtime_error("not a 3-vector");
    return {arr[0].number(), arr[1].number(), arr[2].number()};
  }
};

class JsonParser {
 public:
  explicit JsonParser(const std::string &text) : s_(text) {}
  Json parse() {
    Json v = value();
    ws();
    if (i_ != s_.size()) fail("trailing characters");
    return v;
  }

 private:
  const std::string &s_;
  size_t i_ = 0;

  [[noreturn]] void fail(const std::string &what) const {
    throw std::runtime_error("JSON: " + what + " at byte " + std::to_string(i_));
  }
  void ws() {
    while (i_ < s_.size() && std::isspace(static_cast<unsigned char>(s_[i_]))) ++i_;
  }
  bool eat(char c) {
    ws();
    if (i_ < s_.size() && s_[i_] == c) {
      ++i_;
      return true;
    }
    return false;
  }
  void expect(char c) {
    if (!eat(c)) fail(std::string("expected '") + c + "'");
  }
  bool word(const char *w) {
    size_t n = std::strlen(w);
    if (s_.compare(i_, n, w) == 0) {
      i_ += n;
      return true;
    }
    return false;
  }
  std::string string() {
    expect('"');
    std::string out;
    while (i_ < s_.size() && s_[i_] != '"') {
      char c = s_[i_++];
      if (c == '\\') {
        if (i_ >= s_.size()) fail("bad escape");
        char e = s_[i_++];
        if (e == 'n') c = '\n';
        else if (e == 't') c = '\t';
        else if (e == '"' || e == '\\' || e == '/') c = e;
        else fail("unsupported escape");
      }
      out.push_back(c);
    }
    expect('"');
    return out;
  }
  Json value() {
    ws();
    if (i_ >= s_.size()) fail("unexpected end");
    Json v;
    char c = s_[i_];
    if (c == '{') {
      ++i_;
      v.kind = Json::Obj;
      if (eat('}')) return v;
      do {
        ws();
        std::string k = string();
        expect(':');
        v.obj.emplace_back(std::move(k), value());
      } while (eat(','));
      expect('}');
    } else if (c == '[') {
      ++i_;
      v.kind = Json::Arr;
      if (eat(']')) return v;
      do v.arr.push_back(value());
      while (eat(','));
      expect(']');
    } else if (c == '"') {
      v.kind = Json::Str;
      v.str = string();
    } else if (word("true")) {
      v.kind = Json::Bool;
      v.b = true;
    } else if (word("false")) {
      v.kind = Json::Bool;
    } else if (word("null")) {
    } else {
      const char *start = s_.c_str() + i_;
      char *end = nullptr;
      v.num = std::strtod(start, &end);
      if (end == start) fail("bad value");
      v.kind = Json::Num;
      i_ += static_cast<size_t>(end - start);
    }
    return v;
  }
};

// ---------------------------------------------------------------- the problem

struct Box {
  std::array<double, 3> lo, hi;
};

struct Problem {
  std::string scene, object;
  Box workspace;
  std::array<double, 3> start, goal, local_min, local_max;
  std::vector<Box> obstacles;
  size_t parts = 0, exact = 0;
};

Problem read_problem(const std::string &path) {
  std::string text;
  if (path == "-") {
    text.assign(std::istreambuf_iterator<char>(std::cin), {});
  } else {
    std::ifstream f(path);
    if (!f) throw std::runtime_error("cannot read " + path);
    text.assign(std::istreambuf_iterator<char>(f), {});
  }
  Json j = JsonParser(text).parse();
  Problem p;
  p.scene = j["scene"].str;
  const Json &o = j["object"];
  p.object = o["name"].str;
  if (!o["axis_aligned_box"].b)
    std::cerr << "warning: object '" << p.object
              << "' is not an axis-aligned box; planning for its bounds\n";
  p.workspace = {j["workspace"]["min"].vec3(), j["workspace"]["max"].vec3()};
  p.start = o["start"].vec3();
  p.goal = o["goal"].vec3();
  p.local_min = o["local_min"].vec3();
  p.local_max = o["local_max"].vec3();
  for (const Json &ob : j["obstacles"].arr)
    for (const Json &part : ob["parts"].arr) {
      p.obstacles.push_back({part["min"].vec3(), part["max"].vec3()});
      ++p.parts;
      p.exact += part["aabb_exact"].b ? 1 : 0;
    }
  return p;
}

// Exact validity of the translating box: inside the (shrunk) bounds, and no positive-volume
// overlap with any obstacle box (touching is free).
class BoxValidity : public ob::StateValidityChecker {
 public:
  BoxValidity(const ob::SpaceInformationPtr &si, const Problem &p)
      : ob::StateValidityChecker(si), p_(p) {}
  bool isValid(const ob::State *state) const override {
    if (!si_->satisfiesBounds(state)) return false;
    const double *x = state->as<ob::RealVectorStateSpace::StateType>()->values;
    double lo[3], hi[3];
    for (int k = 0; k < 3; ++k) {
      lo[k] = x[k] + p_.local_min[k];
      hi[k] = x[k] + p_.local_max[k];
    }
    for (const Box &b : p_.obstacles)
      if (lo[0] < b.hi[0] && b.lo[0] < hi[0] && lo[1] < b.hi[1] && b.lo[1] < hi[1] &&
          lo[2] < b.hi[2] && b.lo[2] < hi[2])
        return false;
    return true;
  }

 private:
  const Problem &p_;
};

// What a child reports for one seed.
struct Outcome {
  int status = ob::PlannerStatus::UNKNOWN;
  int exact = 0;
  double solve_s = 0.0, setup_s = 0.0, length = 0.0, range = 0.0, fraction = 0.0;
  int states = 0;
  int start_valid = 0, goal_valid = 0;
};

Outcome plan_once(const Problem &p, unsigned seed, double time_limit, double resolution) {
  ompl::RNG::setSeed(seed);  // before any OMPL object (and RNG) exists in this process
  auto space = std::make_shared<ob::RealVectorStateSpace>(3);
  ob::RealVectorBounds bounds(3);
  for (int k = 0; k < 3; ++k) {
    bounds.setLow(k, p.workspace.lo[k] - p.local_min[k]);
    bounds.setHigh(k, p.workspace.hi[k] - p.local_max[k]);
  }
  space->setBounds(bounds);
  space->setLongestValidSegmentFraction(resolution / space->getMaximumExtent());
  auto t0 = std::chrono::steady_clock::now();
  og::SimpleSetup ss(space);
  ss.setStateValidityChecker(std::make_shared<BoxValidity>(ss.getSpaceInformation(), p));
  ob::ScopedState<ob::RealVectorStateSpace> start(space), goal(space);
  for (int k = 0; k < 3; ++k) {
    start[k] = p.start[k];
    goal[k] = p.goal[k];
  }
  ss.setStartAndGoalStates(start, goal);
  auto planner = std::make_shared<og::RRTConnect>(ss.getSpaceInformation());
  ss.setPlanner(planner);
  ss.setup();
  auto t1 = std::chrono::steady_clock::now();
  Outcome r;
  r.setup_s = std::chrono::duration<double>(t1 - t0).count();
  r.range = planner->getRange();
  r.fraction = space->getLongestValidSegmentFraction();
  r.start_valid = ss.getStateValidityChecker()->isValid(start.get());
  r.goal_valid = ss.getStateValidityChecker()->isValid(goal.get());
  ob::PlannerStatus st = ss.solve(time_limit);
  r.status = static_cast<ob::PlannerStatus::StatusType>(st);
  r.solve_s = ss.getLastPlanComputationTime();
  r.exact = st == ob::PlannerStatus::EXACT_SOLUTION && ss.haveExactSolutionPath();
  if (ss.haveSolutionPath()) {
    r.states = static_cast<int>(ss.getSolutionPath().getStateCount());
    r.length = ss.getSolutionPath().length();
  }
  return r;
}

// Runs plan_once in a forked child, so that every seed starts from a fresh OMPL RNG state.
Outcome plan_in_child(const Problem &p, unsigned seed, double time_limit, double resolution) {
  int fd[2];
  if (pipe(fd) != 0) throw std::runtime_error("pipe failed");
  std::cout.flush();
  std::cerr.flush();
  pid_t pid = fork();
  if (pid < 0) throw std::runtime_error("fork failed");
  if (pid == 0) {
    close(fd[0]);
    Outcome r;
    int code = 0;
    try {
      r = plan_once(p, seed, time_limit, resolution);
    } catch (const std::exception &e) {
      std::cerr << "seed " << seed << ": " << e.what() << "\n";
      code = 1;
    }
    ssize_t n = write(fd[1], &r, sizeof r);
    close(fd[1]);
    _exit(n == static_cast<ssize_t>(sizeof r) ? code : 1);
  }
  close(fd[1]);
  Outcome r;
  ssize_t n = read(fd[0], &r, sizeof r);
  close(fd[0]);
  int wstatus = 0;
  waitpid(pid, &wstatus, 0);
  if (n != static_cast<ssize_t>(sizeof r) || !WIFEXITED(wstatus) || WEXITSTATUS(wstatus) != 0)
    throw std::runtime_error("child for seed " + std::to_string(seed) + " failed");
  return r;
}

double median(std::vector<double> v) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

double mean(const std::vector<double> &v) {
  return v.empty() ? NAN : std::accumulate(v.begin(), v.end(), 0.0) / v.size();
}

int main(int argc, char **argv) {
  unsigned seeds = 30;
  double time_limit = 10.0, resolution = 0.01;
  std::string input;
  for (int a = 1; a < argc; ++a) {
    std::string s = argv[a];
    if (s == "--seeds" && a + 1 < argc) seeds = static_cast<unsigned>(std::stoul(argv[++a]));
    else if (s == "--time-limit" && a + 1 < argc) time_limit = std::stod(argv[++a]);
    else if (s == "--resolution" && a + 1 < argc) resolution = std::stod(argv[++a]);
    else if (input.empty() && (s == "-" || s.rfind("--", 0) != 0)) input = s;
    else {
      std::cerr << "usage: rrtconnect [--seeds N] [--time-limit S] [--resolution M] BOXES.json\n";
      return 2;
    }
  }
  if (input.empty()) {
    std::cerr << "usage: rrtconnect [--seeds N] [--time-limit S] [--resolution M] BOXES.json\n";
    return 2;
  }
  try {
    ompl::msg::setLogLevel(ompl::msg::LOG_WARN);
    Problem p = read_problem(input);
    std::printf(
        "OMPL %d.%d.%d RRTConnect, scene %s, object %s: %zu obstacle boxes (%zu exact AABBs)\n",
        OMPL_MAJOR_VERSION, OMPL_MINOR_VERSION, OMPL_PATCH_VERSION, p.scene.c_str(),
        p.object.c_str(), p.parts, p.exact);
    std::vector<double> solve_ms, total_ms;
    Outcome first;
    for (unsigned seed = 1; seed <= seeds; ++seed) {
      Outcome r = plan_in_child(p, seed, time_limit, resolution);
      if (seed == 1) {
        first = r;
        std::printf("range %.4f m, longest valid segment fraction %.6g (%.4f m), time limit %g s\n",
                    r.range, r.fraction, resolution, time_limit);
        if (!r.start_valid || !r.goal_valid)
          std::printf("WARNING: start %s, goal %s\n", r.start_valid ? "valid" : "INVALID",
                      r.goal_valid ? "valid" : "INVALID");
      }
      std::printf("seed %2u  %-22s solve %9.3f ms  setup %7.3f ms  states %3d  length %.3f m\n",
                  seed, ob::PlannerStatus(static_cast<ob::PlannerStatus::StatusType>(r.status))
                            .asString().c_str(),
                  r.solve_s * 1e3, r.setup_s * 1e3, r.states, r.length);
      if (r.exact) {
        solve_ms.push_back(r.solve_s * 1e3);
        total_ms.push_back((r.solve_s + r.setup_s) * 1e3);
      }
    }
    std::printf("exact solutions: %zu/%u\n", solve_ms.size(), seeds);
    std::printf("solve ms: median %.3f  mean %.3f   (setup + solve: median %.3f  mean %.3f)\n",
                median(solve_ms), mean(solve_ms), median(total_ms), mean(total_ms));
  } catch (const std::exception &e) {
    std::cerr << "error: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
