// The cable networks' ablation (the seed paper's Tables I and II) for both arms of bar_lab:
// architectures of 1-3 hidden layers x 16/32/64 units, each trained on the simulated data of
// `scripts/cable data` (build/cable/bar_lab_<arm>.txt, 80/10/10 split, seed 1), with
//   errors  train and test RMSE of points along the cable against the simulated chain, the p99
//           and maximum test error (cm), epochs and training time — printed as Table I;
//   timing  Google Benchmark: batched inference of 4096 inputs (per sample), one input, and one
//           input with its Jacobian d residuals / d inputs — printed as Table II.
// Usage: bench_cable [--data DIR] [benchmark flags]

#include "cast/cable/cable_dataset.hpp"
#include "cast/cable/cable_training.hpp"
#include "cast/robot/builtin_robots.hpp"

#include <benchmark/benchmark.h>

#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <map>
#include <memory>
#include <string>
#include <vector>

namespace {

using namespace cast;

struct Trained {
  std::string arm;
  std::vector<int> hidden;
  std::unique_ptr<cable::CableModel> model;
  double train_s = 0.0;
  Eigen::MatrixXd batch;  // 4096 scaled inputs
};

std::string label(const std::vector<int>& hidden) {
  std::string text;
  for (int width : hidden) {
    if (!text.empty()) text += 'x';
    text += std::to_string(width);
  }
  return text;
}

// Records each benchmark's time per iteration (ns) by name, and prints as usual.
class Collector : public benchmark::ConsoleReporter {
 public:
  void ReportRuns(const std::vector<Run>& runs) override {
    for (const Run& run : runs) times_ns[run.benchmark_name()] = run.GetAdjustedRealTime();
    ConsoleReporter::ReportRuns(runs);
  }
  std::map<std::string, double> times_ns;
};

}  // namespace

int main(int argc, char** argv) {
  std::filesystem::path dir = std::filesystem::path(CAST_BINARY_DIR) / "cable";
  int out = 1;
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--data") == 0 && i + 1 < argc) {
      dir = argv[++i];
    } else {
      argv[out++] = argv[i];
    }
  }
  argc = out;
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;

  const auto robot = robot::loadBuiltinRobot("bar_lab");
  std::vector<Trained> trained;
  for (const std::string arm : {"robot1", "robot2"}) {
    const std::filesystem::path file = dir / ("bar_lab_" + arm + ".txt");
    if (!std::filesystem::exists(file)) {
      std::cerr << "bench_cable: no data at " << file << " (run scripts/cable data)\n";
      return 2;
    }
    const cable::CableDataset data = cable::readDataset(file);
    const std::string fingerprint = cable::fileFingerprint(file);
    for (int depth = 1; depth <= 3; ++depth) {
      for (int width : {16, 32, 64}) {
        Trained t;
        t.arm = arm;
        t.hidden.assign(depth, width);
        cable::TrainingOptions options;
        options.hidden = t.hidden;
        const auto begin = std::chrono::steady_clock::now();
        t.model = std::make_unique<cable::CableModel>(
            cable::trainCableModel(data, fingerprint, *robot, options));
        t.train_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - begin).count();
        t.batch.resize(data.inputs.rows(), 4096);
        for (Eigen::Index k = 0; k < 4096; ++k) {
          t.batch.col(k) = t.model->scaled(data.inputs.col(k % data.samples()));
        }
        std::fprintf(stderr, "bench_cable: %s %s trained in %.1f s, test RMSE %.2f cm\n",
                     arm.c_str(), label(t.hidden).c_str(), t.train_s,
                     100.0 * t.model->figures().test_rmse_m);
        trained.push_back(std::move(t));
      }
    }
  }

  for (const Trained& t : trained) {
    const std::string name = "Cable/" + t.arm + "/" + label(t.hidden);
    const cable::Mlp& network = t.model->network(0);
    benchmark::RegisterBenchmark((name + "/batch4096").c_str(),
                                 [&t, &network](benchmark::State& state) {
                                   cable::MlpWorkspace ws;
                                   Eigen::MatrixXd Y;
                                   for (auto _ : state) {
                                     network.evaluateBatch(t.batch, Y, ws);
                                     benchmark::DoNotOptimize(Y.data());
                                   }
                                   state.SetItemsProcessed(state.iterations() * 4096);
                                 });
    benchmark::RegisterBenchmark((name + "/single").c_str(),
                                 [&t, &network](benchmark::State& state) {
                                   cable::MlpWorkspace ws;
                                   Eigen::VectorXd y(network.outputs());
                                   Eigen::Index k = 0;
                                   for (auto _ : state) {
                                     network.evaluate(t.batch.col(k), y, nullptr, ws);
                                     benchmark::DoNotOptimize(y.data());
                                     k = (k + 1) % t.batch.cols();
                                   }
                                 });
    benchmark::RegisterBenchmark((name + "/single_jacobian").c_str(),
                                 [&t, &network](benchmark::State& state) {
                                   cable::MlpWorkspace ws;
                                   Eigen::VectorXd y(network.outputs());
                                   Eigen::MatrixXd J;
                                   Eigen::Index k = 0;
                                   for (auto _ : state) {
                                     network.evaluate(t.batch.col(k), y, &J, ws);
                                     benchmark::DoNotOptimize(J.data());
                                     k = (k + 1) % t.batch.cols();
                                   }
                                 });
  }
  Collector collector;
  benchmark::RunSpecifiedBenchmarks(&collector);

  std::printf("\nTable I: prediction errors of points along the cable (cm), test split\n");
  std::printf("%-7s %-9s %8s %8s %8s %8s %7s %8s\n", "arm", "hidden", "train", "test", "p99", "max",
              "epochs", "train_s");
  for (const Trained& t : trained) {
    const cable::CableModelFigures& f = t.model->figures();
    std::printf("%-7s %-9s %8.2f %8.2f %8.2f %8.2f %7d %8.1f\n", t.arm.c_str(),
                label(t.hidden).c_str(), 100 * f.train_rmse_m, 100 * f.test_rmse_m,
                100 * f.test_p99_m, 100 * f.test_max_m, f.epochs, t.train_s);
  }
  std::printf("\nTable II: inference time (us per sample)\n");
  std::printf("%-7s %-9s %10s %10s %16s\n", "arm", "hidden", "batch4096", "single",
              "single+jacobian");
  for (const Trained& t : trained) {
    const std::string name = "Cable/" + t.arm + "/" + label(t.hidden);
    auto us = [&](const std::string& suffix, double per) {
      const auto found = collector.times_ns.find(name + suffix);
      return found == collector.times_ns.end() ? -1.0 : found->second / per / 1e3;
    };
    std::printf("%-7s %-9s %10.3f %10.3f %16.3f\n", t.arm.c_str(), label(t.hidden).c_str(),
                us("/batch4096", 4096.0), us("/single", 1.0), us("/single_jacobian", 1.0));
  }
  return 0;
}
