// The cable networks' ablation (the seed paper's Tables I and II) for both arms of bar_lab, in two
// settings (docs/cable.md):
//   model  the housing of the robot model, simulated with contacts (build/cable/bar_lab_<arm>.txt
//          of `scripts/cable data`);
//   paper  the seed paper's housing without contacts, `cast cable simulate --setting paper`
//          (build/cable/bar_lab_<arm>_paper.txt), for a side-by-side with the paper's tables.
// Per setting and arm: the mean predictor (the training split's mean residuals) as the first row,
// then 1-3 hidden layers x 16/32/64 units trained with the default options (80/10/10 split,
// seed 1), with
//   errors  train and test RMSE of points along the cable against the simulated chain, the p99
//           and maximum test error (cm), epochs and training time;
//   timing  Google Benchmark: batched inference of 4096 inputs (per sample), one input, and one
//           input with its Jacobian d residuals / d joint values (CableModel::residuals, what the
//           cable factor calls).
// Printed as one table per setting; the errors are also counters of the timing benchmarks, so
// results/bench/cable.json holds them.
// Trainings run on all hardware threads (each is deterministic; the figures do not depend on it).
// Usage: bench_cable [--data DIR] [benchmark flags]

#include "cast/cable/cable_dataset.hpp"
#include "cast/cable/cable_training.hpp"
#include "cast/robot/builtin_robots.hpp"

#include <benchmark/benchmark.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <map>
#include <memory>
#include <string>
#include <thread>
#include <vector>

namespace {

using namespace cast;

constexpr Eigen::Index kBatch = 4096;

struct Data {
  std::string setting;
  std::string arm;
  cable::CableDataset samples;
  std::string fingerprint;
};

struct Row {
  const Data* data = nullptr;
  std::vector<int> hidden;  // empty: the mean predictor
  std::unique_ptr<cable::CableModel> model;
  cable::CurveErrors train, test;
  double train_s = 0.0;
  Eigen::MatrixXd inputs;  // kBatch joint values
  Eigen::MatrixXd scaled;  // the same, scaled

  std::string label() const {
    if (hidden.empty()) return "mean";
    std::string text;
    for (int width : hidden) {
      if (!text.empty()) text += 'x';
      text += std::to_string(width);
    }
    return text;
  }
  std::string name() const { return "Cable/" + data->setting + "/" + data->arm + "/" + label(); }
};

// The model whose network predicts the training split's mean residuals whatever the inputs.
cable::CableModel meanPredictor(const cable::CableModel& like, const cable::CableDataset& data,
                                const cable::DatasetSplit& split) {
  const auto outputs = static_cast<Eigen::Index>(like.network(0).outputs());
  Eigen::VectorXd mean = Eigen::VectorXd::Zero(outputs);
  for (int k : split.train)
    mean += Eigen::Map<const Eigen::VectorXd>(data.residuals[k].data(), outputs);
  mean /= static_cast<double>(split.train.size());
  const cable::Mlp network(
      {{Eigen::MatrixXd::Zero(outputs, static_cast<Eigen::Index>(like.inputNames().size())),
        mean}});
  return cable::CableModel(like.robot(), like.cable(), like.inputNames(), like.inputLower(),
                           like.inputUpper(), like.basis().nodes(), {network}, like.figures());
}

void train(Row& row, const robot::RobotModel& robot) {
  const cable::CableDataset& data = row.data->samples;
  cable::TrainingOptions options;
  options.hidden = row.hidden.empty() ? std::vector<int>{1} : row.hidden;
  if (row.hidden.empty()) options.max_epochs = 1;  // only the model's limits and names are used
  const auto begin = std::chrono::steady_clock::now();
  cable::CableModel trained = cable::trainCableModel(data, row.data->fingerprint, robot, options);
  row.train_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - begin).count();
  const cable::DatasetSplit split = cable::splitDataset(data, options.seed);
  if (row.hidden.empty()) {
    trained = meanPredictor(trained, data, split);
    row.train_s = 0.0;
  }
  row.train = cable::curveErrors(trained, data, split.train);
  row.test = cable::curveErrors(trained, data, split.test);
  row.model = std::make_unique<cable::CableModel>(std::move(trained));
  row.inputs.resize(data.inputs.rows(), kBatch);
  row.scaled.resize(data.inputs.rows(), kBatch);
  for (Eigen::Index k = 0; k < kBatch; ++k) {
    row.inputs.col(k) = data.inputs.col(k % data.samples());
    row.scaled.col(k) = row.model->scaled(row.inputs.col(k));
  }
}

void setCounters(benchmark::State& state, const Row& row) {
  state.counters["train_rmse_cm"] = 100.0 * row.train.rmse_m;
  state.counters["test_rmse_cm"] = 100.0 * row.test.rmse_m;
  state.counters["test_p99_cm"] = 100.0 * row.test.p99_m;
  state.counters["test_max_cm"] = 100.0 * row.test.max_m;
}

void registerTiming(const Row& row) {
  benchmark::RegisterBenchmark((row.name() + "/batch4096").c_str(),
                               [&row](benchmark::State& state) {
                                 cable::MlpWorkspace ws;
                                 Eigen::MatrixXd Y;
                                 for (auto _ : state) {
                                   row.model->network(0).evaluateBatch(row.scaled, Y, ws);
                                   benchmark::DoNotOptimize(Y.data());
                                 }
                                 state.SetItemsProcessed(state.iterations() * kBatch);
                                 setCounters(state, row);
                               });
  benchmark::RegisterBenchmark((row.name() + "/single").c_str(), [&row](benchmark::State& state) {
    cable::MlpWorkspace ws;
    Eigen::VectorXd rho(row.model->network(0).outputs());
    Eigen::Index k = 0;
    for (auto _ : state) {
      row.model->residuals(0, row.inputs.col(k), rho, nullptr, ws);
      benchmark::DoNotOptimize(rho.data());
      k = (k + 1) % kBatch;
    }
  });
  benchmark::RegisterBenchmark((row.name() + "/single_jacobian").c_str(),
                               [&row](benchmark::State& state) {
                                 cable::MlpWorkspace ws;
                                 Eigen::VectorXd rho(row.model->network(0).outputs());
                                 Eigen::MatrixXd J;
                                 Eigen::Index k = 0;
                                 for (auto _ : state) {
                                   row.model->residuals(0, row.inputs.col(k), rho, &J, ws);
                                   benchmark::DoNotOptimize(J.data());
                                   k = (k + 1) % kBatch;
                                 }
                               });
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

void printTable(const std::string& setting, const std::vector<Row>& rows,
                const Collector& collector) {
  std::printf("\nSetting %s: errors of points along the cable (cm), inference (us per sample)\n",
              setting.c_str());
  std::printf("%-7s %-9s %7s %7s %7s %7s %6s %8s %8s %8s %9s\n", "arm", "hidden", "train", "test",
              "p99", "max", "epochs", "train_s", "batched", "single", "single+J");
  for (const Row& row : rows) {
    if (row.data->setting != setting) continue;
    auto us = [&](const std::string& suffix, double per) {
      const auto found = collector.times_ns.find(row.name() + suffix);
      return found == collector.times_ns.end() ? -1.0 : found->second / per / 1e3;
    };
    std::printf("%-7s %-9s %7.2f %7.2f %7.2f %7.2f %6d %8.1f %8.3f %8.3f %9.3f\n",
                row.data->arm.c_str(), row.label().c_str(), 100 * row.train.rmse_m,
                100 * row.test.rmse_m, 100 * row.test.p99_m, 100 * row.test.max_m,
                row.hidden.empty() ? 0 : row.model->figures().epochs, row.train_s,
                us("/batch4096", static_cast<double>(kBatch)), us("/single", 1.0),
                us("/single_jacobian", 1.0));
  }
}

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
  std::vector<std::unique_ptr<Data>> data;
  for (const std::string setting : {"model", "paper"}) {
    for (const std::string arm : {"robot1", "robot2"}) {
      const std::filesystem::path file =
          dir / ("bar_lab_" + arm + (setting == "paper" ? "_paper" : "") + ".txt");
      if (!std::filesystem::exists(file)) {
        std::cerr << "bench_cable: no data at " << file << " (run scripts/cable data)\n";
        return 2;
      }
      data.push_back(std::make_unique<Data>(
          Data{setting, arm, cable::readDataset(file), cable::fileFingerprint(file)}));
    }
  }
  std::vector<Row> rows;
  for (const auto& d : data) {
    rows.push_back(Row{d.get(), {}, nullptr, {}, {}, 0.0, {}, {}});
    for (int depth = 1; depth <= 3; ++depth) {
      for (int width : {16, 32, 64}) {
        rows.push_back(Row{d.get(), std::vector<int>(depth, width), nullptr, {}, {}, 0.0, {}, {}});
      }
    }
  }
  // The largest networks first, so that the threads finish together.
  std::vector<std::size_t> order(rows.size());
  for (std::size_t k = 0; k < rows.size(); ++k) order[k] = k;
  auto cost = [&](std::size_t k) {
    int sum = 0;
    for (int width : rows[k].hidden) sum += width * width;
    return sum;
  };
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t a, std::size_t b) { return cost(a) > cost(b); });
  std::atomic<std::size_t> next{0};
  auto worker = [&] {
    for (std::size_t k; (k = next++) < order.size();) {
      Row& row = rows[order[k]];
      train(row, *robot);
      std::fprintf(stderr, "bench_cable: %s trained in %.1f s, test RMSE %.2f cm\n",
                   row.name().c_str(), row.train_s, 100.0 * row.test.rmse_m);
    }
  };
  std::vector<std::thread> threads;
  const unsigned count = std::max(1U, std::thread::hardware_concurrency());
  for (unsigned t = 0; t < count; ++t) threads.emplace_back(worker);
  for (std::thread& thread : threads) thread.join();

  for (const Row& row : rows) registerTiming(row);
  Collector collector;
  benchmark::RunSpecifiedBenchmarks(&collector);
  printTable("model", rows, collector);
  printTable("paper", rows, collector);
  return 0;
}
