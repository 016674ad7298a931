#include "cli.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>

#include "annotated_pair.h"

namespace mvfilter {
namespace tools {

Args::Args(int argc, char** argv, const std::vector<std::string>& with_value,
           const std::vector<std::string>& switches) {
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a.size() > 2 && a.compare(0, 2, "--") == 0) {
      if (std::find(switches.begin(), switches.end(), a) != switches.end()) {
        flags[a] = "1";
      } else if (std::find(with_value.begin(), with_value.end(), a) != with_value.end()) {
        if (i + 1 >= argc) throw UsageError(a + " needs a value");
        flags[a] = argv[++i];
      } else {
        throw UsageError("unknown flag " + a);
      }
    } else {
      positional.push_back(a);
    }
  }
}

std::string Args::get(const std::string& flag, const std::string& fallback) const {
  const auto it = flags.find(flag);
  return it == flags.end() ? fallback : it->second;
}

double Args::number(const std::string& flag, double fallback) const {
  if (!has(flag)) return fallback;
  const std::string& s = flags.at(flag);
  char* end = nullptr;
  errno = 0;
  const double v = std::strtod(s.c_str(), &end);
  if (s.empty() || *end != '\0' || !std::isfinite(v) || errno == ERANGE)
    throw UsageError(flag + " needs a finite number, got '" + s + "'");
  return v;
}

int run_tool(const char* name, const char* usage, int (*run)(int, char**), int argc, char** argv) {
  try {
    return run(argc, argv);
  } catch (const UsageError& e) {
    std::fprintf(stderr, "%s: %s\n%s", name, e.what(), usage);
    return kExitBadInput;
  } catch (const FormatError& e) {
    std::fprintf(stderr, "%s: %s\n", name, e.what());
    return kExitBadInput;
  } catch (const InvalidInput& e) {
    std::fprintf(stderr, "%s: %s\n", name, e.what());
    return kExitBadInput;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: %s\n", name, e.what());
    return kExitFailure;
  }
}

Options options_from_args(const Args& args) {
  const std::string mode = args.get("--mode", "default");
  Options o;
  if (mode == "paper")
    o = Options::paper();
  else if (mode != "default")
    throw UsageError("--mode must be default or paper, got '" + mode + "'");
  o.epipolar.epsilon_px = args.number("--epsilon", o.epipolar.epsilon_px);
  if (args.has("--lambda")) {
    o.motion_vector.lambda_policy = LambdaPolicy::kFixed;
    o.motion_vector.lambda = args.number("--lambda", o.motion_vector.lambda);
  }
  const double seed = args.number("--seed", 0);
  if (seed < 0 || seed != std::floor(seed)) throw UsageError("--seed needs a whole number >= 0");
  o.epipolar.ransac.seed = static_cast<std::uint64_t>(seed);
  if (args.has("--no-refine")) o.refine.enabled = false;
  std::string why;
  if (!o.validate(&why)) throw UsageError("invalid options: " + why);
  return o;
}

}  // namespace tools
}  // namespace mvfilter
