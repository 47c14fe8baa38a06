#include "options.hpp"

#include <cerrno>
#include <cmath>
#include <cstdlib>

namespace ddfsam::sim::cli {

void declareGeneratorOptions(Args& args) {
  for (const char* name : {"robots", "poses", "landmarks", "field-half-size", "radius", "poses-per-loop", "max-range",
                           "sigma-odometry-xy", "sigma-odometry-theta", "sigma-bearing", "sigma-range", "frame-sigma-xy",
                           "frame-sigma-theta", "outlier-rate", "seed"})
    args.option(name);
}

bool readGeneratorOptions(Args& args, TeamScenarioParams* p) {
  long long robots = p->robots, poses = p->poses, landmarks = p->landmarks, per_loop = p->poses_per_loop;
  long long seed = static_cast<long long>(p->seed);
  bool ok = args.integer("robots", 1, 64, &robots) && args.integer("poses", 2, 1000000, &poses) &&
            args.integer("landmarks", 0, 65535, &landmarks) && args.integer("poses-per-loop", 3, 1000000, &per_loop) &&
            args.integer("seed", 0, (1LL << 62), &seed) &&
            args.number("field-half-size", 1e-3, 1e6, &p->field_half_size) &&
            args.number("radius", 1e-3, 1e6, &p->radius) && args.number("max-range", 1e-3, 1e6, &p->max_range) &&
            args.number("sigma-odometry-xy", 1e-9, 1e3, &p->sigma_odometry_xy) &&
            args.number("sigma-odometry-theta", 1e-9, 10, &p->sigma_odometry_theta) &&
            args.number("sigma-bearing", 1e-9, 10, &p->sigma_bearing) &&
            args.number("sigma-range", 1e-9, 1e3, &p->sigma_range) &&
            args.number("frame-sigma-xy", 0, 1e3, &p->frame_sigma_xy) &&
            args.number("frame-sigma-theta", 0, 10, &p->frame_sigma_theta) &&
            args.number("outlier-rate", 0, 1, &p->outlier_rate);
  p->robots = static_cast<int>(robots);
  p->poses = static_cast<int>(poses);
  p->landmarks = static_cast<int>(landmarks);
  p->poses_per_loop = static_cast<int>(per_loop);
  p->seed = static_cast<std::uint64_t>(seed);
  return ok;
}

const char* generatorOptionsHelp() {
  return "  --robots N              robots (5)\n"
         "  --poses N               poses per robot (200)\n"
         "  --landmarks N           landmarks (120)\n"
         "  --field-half-size M     landmarks uniform in [-M, M]^2 (40)\n"
         "  --radius M              circle radius (14)\n"
         "  --poses-per-loop N      (60)\n"
         "  --max-range M           sensing range (12)\n"
         "  --sigma-odometry-xy M   (0.05)      --sigma-odometry-theta RAD (0.01)\n"
         "  --sigma-bearing RAD     (0.02)      --sigma-range M (0.10)\n"
         "  --frame-sigma-xy M      perturbation of frames_init (0.5)\n"
         "  --frame-sigma-theta RAD (0.05)\n"
         "  --outlier-rate P        fraction of measurements replaced by random ones (0)\n"
         "  --seed S                (1): same seed, same files\n";
}

bool parseRobust(const std::string& text, factors::RobustKernel* out, std::string* error) {
  if (text == "none") return factors::RobustKernel::make(factors::RobustType::kNone, 1, out) == Status::kOk;
  const std::size_t colon = text.find(':');
  const std::string name = text.substr(0, colon);
  factors::RobustType type;
  if (name == "huber") type = factors::RobustType::kHuber;
  else if (name == "cauchy") type = factors::RobustType::kCauchy;
  else {
    *error = "--robust expects huber:K, cauchy:K or none, got '" + text + "'";
    return false;
  }
  double k = type == factors::RobustType::kHuber ? 1.345 : 2.3849;
  if (colon != std::string::npos) {
    const char* s = text.c_str() + colon + 1;
    char* end = nullptr;
    errno = 0;
    k = std::strtod(s, &end);
    if (end == s || *end != '\0' || errno != 0) {
      *error = "--robust: '" + text.substr(colon + 1) + "' is not a number";
      return false;
    }
  }
  if (factors::RobustKernel::make(type, Scalar(k), out) != Status::kOk) {
    *error = "--robust: the threshold must be a positive finite number, got '" + text + "'";
    return false;
  }
  return true;
}

void declareRadioOptions(Args& args) {
  args.option("radio");
  args.option("share-every");
  args.option("slots");
  args.option("kill");
  args.option("rejoin");
}

void declareCapacityOptions(Args& args) {
  for (const char* name : {"window", "poses", "landmarks", "measurements", "measurements-per-pose", "neighborhood-landmarks"})
    args.option(name);
}

bool readCapacityOptions(Args& args, bool need_poses, Capacities* out, std::string* error) {
  for (const char* name : {"window", "poses", "landmarks", "measurements", "measurements-per-pose", "neighborhood-landmarks"})
    if (args.all(name).size() > 1) {
      *error = std::string("--") + name + " given more than once";
      return false;
    }
  if (args.has("window") && args.has("poses")) {
    *error = "give --window W (a sliding window of W poses) or --poses P (a batch map of P poses), not both";
    return false;
  }
  if (need_poses && !args.has("window") && !args.has("poses")) {
    *error = "needs --window W (a sliding window of W poses) or --poses P (a batch map of P poses)";
    return false;
  }
  // The upper bounds keep every count well inside the library's 32-bit sizes; the library refuses
  // what it cannot lay out (Robot::footprint).
  long long window = 0, poses = 0, landmarks = 0, measurements = 0, per_pose = 0, hood = 0;
  if (!args.integer("window", 2, 10000000, &window) || !args.integer("poses", 1, 10000000, &poses) ||
      !args.integer("landmarks", 1, 65534, &landmarks) || !args.integer("measurements", 1, 100000000, &measurements) ||
      !args.integer("measurements-per-pose", 0, 100000000, &per_pose) ||
      !args.integer("neighborhood-landmarks", 0, 65536, &hood)) {
    *error = args.error();
    return false;
  }
  out->window = static_cast<std::uint32_t>(window);
  out->poses = static_cast<std::uint32_t>(poses);
  out->landmarks = static_cast<std::uint32_t>(landmarks);
  out->measurements = static_cast<std::uint32_t>(measurements);
  out->measurements_per_pose = static_cast<std::uint32_t>(per_pose);
  out->neighborhood_landmarks = static_cast<std::uint32_t>(hood);
  return true;
}

bool parsePrecision(const std::string& text, wire::Precision* out) {
  if (text == "f32") *out = wire::Precision::kFloat32;
  else if (text == "f16") *out = wire::Precision::kFloat16;
  else if (text == "q16") *out = wire::Precision::kQuant16;
  else return false;
  return true;
}

}  // namespace ddfsam::sim::cli
