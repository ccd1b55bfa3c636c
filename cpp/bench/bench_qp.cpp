// Times pivot::qp::DenseQp on the condensed pivot-MPC QPs of a closed-loop run, recorded once per
// horizon through pivot::mpc::record_closed_loop, so every solver variant sees the same instances.
//
//   pivot_bench_qp [--json FILE] [--ticks N] [--passes P] [--horizons 10 20 ...]
//
// Variants per horizon:
//   warm      one DenseQp reused along the sequence (what the controller does)
//   cold      the same solver with reset_warm_start() before every instance
//   llt(H)    only the Cholesky factorisation of H, the floor any range-space solve pays, to
//             show where the time goes
// Each pass runs the whole sequence; the warm solver is reset at the start of each pass so every
// pass sees the same warm-start history. Prints p50/p99/max µs per variant and writes JSON.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#pragma GCC diagnostic ignored "-Warray-bounds"
#endif
#include <sched.h>

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <stdexcept>
#include <string>
#include <vector>

#include "pivot/mpc/closed_loop.hpp"
#include "pivot/qp/dense_qp.hpp"

namespace {

using Clock = std::chrono::steady_clock;
using pivot::mpc::QpInstance;

struct Options {
  std::string json_path;
  int ticks = 150;  // the whole default scenario: 6 moves x 0.5 s at 50 Hz
  int passes = 5;
  std::vector<int> horizons{10, 20};
};

struct Stats {
  double p50_us = 0.0;
  double p99_us = 0.0;
  double max_us = 0.0;
  double mean_iterations = 0.0;
  int not_solved = 0;  // instances whose status was not kSolved
};

struct Row {
  int horizon = 0;
  int variables = 0;
  int constraints = 0;
  int instances = 0;
  std::string variant;
  Stats stats;
};

double percentile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  const double pos = q * static_cast<double>(v.size() - 1);
  const auto lo = static_cast<std::size_t>(pos);
  const std::size_t hi = std::min(lo + 1, v.size() - 1);
  return v[lo] + (pos - static_cast<double>(lo)) * (v[hi] - v[lo]);
}

Stats summarise(const std::vector<double>& times_us, double iteration_sum, int not_solved) {
  Stats s;
  s.p50_us = percentile(times_us, 0.50);
  s.p99_us = percentile(times_us, 0.99);
  s.max_us = *std::max_element(times_us.begin(), times_us.end());
  s.mean_iterations = iteration_sum / static_cast<double>(times_us.size());
  s.not_solved = not_solved;
  return s;
}

double elapsed_us(Clock::time_point start) {
  return std::chrono::duration<double, std::micro>(Clock::now() - start).count();
}

Stats time_dense_qp(const std::vector<QpInstance>& qps, bool warm, int passes) {
  const auto n = qps.front().H.rows();
  const auto m = qps.front().C.rows();
  pivot::qp::DenseQp solver(n, m);
  std::vector<double> times;
  times.reserve(qps.size() * passes);
  double iterations = 0.0;
  int not_solved = 0;
  for (int pass = 0; pass < passes; ++pass) {
    solver.reset_warm_start();
    for (const QpInstance& qp : qps) {
      if (!warm) solver.reset_warm_start();
      const auto start = Clock::now();
      const pivot::qp::Status status = solver.solve(qp.H, qp.g, qp.C, qp.l, qp.u);
      times.push_back(elapsed_us(start));
      iterations += solver.iterations();
      if (status != pivot::qp::Status::kSolved) ++not_solved;
    }
  }
  return summarise(times, iterations, not_solved);
}

Stats time_cholesky_floor(const std::vector<QpInstance>& qps, int passes) {
  const auto n = qps.front().H.rows();
  Eigen::LLT<Eigen::MatrixXd> llt(n);
  std::vector<double> times;
  times.reserve(qps.size() * passes);
  double sink = 0.0;
  for (int pass = 0; pass < passes; ++pass) {
    for (const QpInstance& qp : qps) {
      const auto start = Clock::now();
      llt.compute(qp.H);
      times.push_back(elapsed_us(start));
      sink += llt.matrixLLT()(0, 0);
    }
  }
  if (sink == 12345.678) std::puts("");  // keeps the work observable
  return summarise(times, 0.0, 0);
}

Options parse(int argc, char** argv) {
  Options o;
  auto need = [&](int i) {
    if (i + 1 >= argc) throw std::invalid_argument(std::string(argv[i]) + " needs a value");
  };
  auto integer = [](const std::string& flag, const char* text, int min) {
    char* end = nullptr;
    const long v = std::strtol(text, &end, 10);
    if (end == text || *end != '\0' || v < min) {
      throw std::invalid_argument(flag + " = '" + text + "' is invalid; expected an integer >= " +
                                  std::to_string(min));
    }
    return static_cast<int>(v);
  };
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--json") {
      need(i);
      o.json_path = argv[++i];
    } else if (a == "--ticks") {
      need(i);
      o.ticks = integer(a, argv[++i], 1);
    } else if (a == "--passes") {
      need(i);
      o.passes = integer(a, argv[++i], 1);
    } else if (a == "--horizons") {
      o.horizons.clear();
      while (i + 1 < argc && argv[i + 1][0] != '-') o.horizons.push_back(integer(a, argv[++i], 1));
      if (o.horizons.empty()) throw std::invalid_argument("--horizons needs at least one value");
    } else if (a == "-h" || a == "--help") {
      std::cout << "usage: pivot_bench_qp [--json FILE] [--ticks N] [--passes P] "
                   "[--horizons 10 20 ...]\n";
      std::exit(0);
    } else {
      throw std::invalid_argument("unknown argument '" + a + "'; see --help");
    }
  }
  return o;
}

void write_json(const std::string& path, const Options& o, const std::vector<Row>& rows) {
  std::ofstream out(path);
  if (!out) throw std::runtime_error("cannot open '" + path + "' for writing");
  out << "{\n  \"benchmark\": \"pivot_bench_qp\",\n  \"ticks\": " << o.ticks
      << ",\n  \"passes\": " << o.passes << ",\n  \"results\": [\n";
  for (std::size_t k = 0; k < rows.size(); ++k) {
    const Row& r = rows[k];
    out << "    {\"horizon\": " << r.horizon << ", \"variables\": " << r.variables
        << ", \"constraints\": " << r.constraints << ", \"instances\": " << r.instances
        << ", \"solver\": \"" << r.variant << "\", \"p50_us\": " << r.stats.p50_us
        << ", \"p99_us\": " << r.stats.p99_us << ", \"max_us\": " << r.stats.max_us
        << ", \"mean_iterations\": " << r.stats.mean_iterations
        << ", \"not_solved\": " << r.stats.not_solved << "}" << (k + 1 < rows.size() ? "," : "")
        << "\n";
  }
  out << "  ]\n}\n";
}

}  // namespace

int main(int argc, char** argv) {
  Options options;
  try {
    options = parse(argc, argv);
  } catch (const std::exception& e) {
    std::cerr << "pivot_bench_qp: " << e.what() << "\n";
    return 2;
  }
  // One core for the whole run: a thread that migrates between cores mid-run shows up as a
  // second mode in the timings (seen here: medians of 30 and 42 us from identical runs).
  cpu_set_t one_core;
  CPU_ZERO(&one_core);
  CPU_SET(sched_getcpu() < 0 ? 0 : sched_getcpu(), &one_core);
  const bool pinned = sched_setaffinity(0, sizeof(one_core), &one_core) == 0;
  std::printf("(pinned to one core: %s)\n", pinned ? "yes" : "no");
  try {
    std::vector<Row> rows;
    std::printf("| n_p | n x m | instances | solver | p50 us | p99 us | max us | mean iters | "
                "not solved |\n|---|---|---|---|---|---|---|---|---|\n");
    for (const int horizon : options.horizons) {
      pivot::mpc::Settings settings;
      settings.horizon = horizon;
      const std::vector<QpInstance> qps = pivot::mpc::record_closed_loop(settings, options.ticks);
      const std::pair<const char*, Stats> variants[] = {
          {"ours-warm", time_dense_qp(qps, /*warm=*/true, options.passes)},
          {"ours-cold", time_dense_qp(qps, /*warm=*/false, options.passes)},
          {"llt(H) only", time_cholesky_floor(qps, options.passes)},
      };
      for (const auto& [name, s] : variants) {
        Row r;
        r.horizon = horizon;
        r.variables = static_cast<int>(qps.front().H.rows());
        r.constraints = static_cast<int>(qps.front().C.rows());
        r.instances = static_cast<int>(qps.size());
        r.variant = name;
        r.stats = s;
        std::printf("| %d | %d x %d | %d x %d | %s | %.1f | %.1f | %.1f | %.2f | %d |\n", horizon,
                    r.variables, r.constraints, r.instances, options.passes, name, s.p50_us,
                    s.p99_us, s.max_us, s.mean_iterations, s.not_solved);
        rows.push_back(r);
      }
    }
    if (!options.json_path.empty()) {
      write_json(options.json_path, options, rows);
      std::printf("wrote %s\n", options.json_path.c_str());
    }
  } catch (const std::exception& e) {
    std::cerr << "pivot_bench_qp: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
