#include "cast/cable/cable_dataset.hpp"

#include "cast/cable/chebyshev.hpp"
#include "cast/cable/mlp_training.hpp"
#include "text_file.hpp"

#include <atomic>
#include <chrono>
#include <cstdio>
#include <exception>
#include <fstream>
#include <iomanip>
#include <mutex>
#include <sstream>
#include <thread>

namespace cast::cable {
namespace {

constexpr const char* kMagic = "cast-cable-data";
constexpr int kVersion = 2;

}  // namespace

std::vector<CableDataset> generateDatasets(const CableSimulator& simulator,
                                           const std::string& robot_id,
                                           const GenerationOptions& options,
                                           GenerationReport& report,
                                           const std::function<void(int done)>& progress) {
  if (options.samples < 1) throw std::invalid_argument("samples must be at least 1");
  if (options.starts.empty()) throw std::invalid_argument("starts must name at least one start");
  const ChebyshevBasis basis(options.nodes);
  const robot::RobotModel& model = simulator.model();
  const robot::Cable& cable = simulator.cable();
  const auto begin_all = std::chrono::steady_clock::now();
  const int n_in = static_cast<int>(cable.inputs.size());
  const int n_starts = static_cast<int>(options.starts.size());

  std::vector<CableDataset> sets(static_cast<std::size_t>(n_starts));
  for (int b = 0; b < n_starts; ++b) {
    CableDataset& data = sets[static_cast<std::size_t>(b)];
    data.robot = robot_id;
    data.cable = cable.name;
    for (int index : cable.inputs) data.input_names.push_back(model.actuatedJoint(index).name);
    data.particles = simulator.settings().particles;
    data.nodes = options.nodes;
    data.seed = options.seed;
    data.start = options.starts[static_cast<std::size_t>(b)];
    data.inputs.resize(n_in, options.samples);
    data.chains.resize(options.samples);
    data.residuals.resize(options.samples);
    data.frames.resize(options.samples);
    data.rested.resize(options.samples);
  }

  // Draw in order on one thread, simulate in parallel, keep the samples whose rest shapes are
  // outside the arm, and draw again for the rest: the data does not depend on the thread count.
  report = {};
  SplitMix64 rng(options.seed);
  robot::KinematicsWorkspace ws(model);
  const auto draw = [&]() {
    Eigen::VectorXd inputs(n_in);
    for (;;) {
      for (int i = 0; i < n_in; ++i) {
        const robot::JointLimits& limits = model.actuatedJoint(cable.inputs[i]).limits;
        inputs[i] = limits.lower + (limits.upper - limits.lower) * rng.uniform();
      }
      if (simulator.selfColliding(inputs, ws)) {
        ++report.rejected_self_colliding;
      } else if (simulator.attachmentInsideArm(inputs, ws)) {
        ++report.rejected_attachment_inside;
      } else {
        return inputs;
      }
    }
  };

  const int threads = std::max(
      1, std::min(options.samples, options.threads > 0
                                       ? options.threads
                                       : static_cast<int>(std::thread::hardware_concurrency())));
  std::mutex progress_mutex;
  int done = 0;
  std::vector<double> busy(threads, 0.0);
  for (int kept = 0; kept < options.samples;) {
    const int round = options.samples - kept;
    Eigen::MatrixXd candidates(n_in, round);
    for (int k = 0; k < round; ++k) candidates.col(k) = draw();
    std::vector<CableRest> rests(static_cast<std::size_t>(round * n_starts));
    std::atomic<int> next{0};
    std::exception_ptr failure;
    auto work = [&](int thread) {
      robot::KinematicsWorkspace thread_ws(model);
      for (int k = next++; k < round; k = next++) {
        try {
          const auto begin = std::chrono::steady_clock::now();
          for (int b = 0; b < n_starts; ++b) {
            rests[static_cast<std::size_t>(k * n_starts + b)] = simulator.rest(
                candidates.col(k), thread_ws, options.starts[static_cast<std::size_t>(b)]);
          }
          busy[thread] +=
              std::chrono::duration<double>(std::chrono::steady_clock::now() - begin).count();
        } catch (...) {
          std::lock_guard lock(progress_mutex);
          if (!failure) failure = std::current_exception();
          next = round;
          return;
        }
        std::lock_guard lock(progress_mutex);
        ++done;
        if (progress) progress(done);
      }
    };
    std::vector<std::thread> pool;
    for (int t = 1; t < threads; ++t) pool.emplace_back(work, t);
    work(0);
    for (std::thread& thread : pool) thread.join();
    if (failure) std::rethrow_exception(failure);
    for (int k = 0; k < round; ++k) {
      bool inside = false;
      for (int b = 0; b < n_starts; ++b)
        inside |= rests[static_cast<std::size_t>(k * n_starts + b)].inside_arm;
      if (inside) {
        ++report.rejected_rest_inside;
        continue;
      }
      bool rested = true;
      for (int b = 0; b < n_starts; ++b) {
        CableRest& rest = rests[static_cast<std::size_t>(k * n_starts + b)];
        CableDataset& data = sets[static_cast<std::size_t>(b)];
        data.inputs.col(kept) = candidates.col(k);
        data.residuals[kept] = fitNodalResiduals(basis, rest.chain_F);
        data.chains[kept] = std::move(rest.chain_F);
        data.frames[kept] = rest.rod.frames;
        data.rested[kept] = rest.rod.rested;
        rested &= rest.rod.rested;
      }
      report.not_rested += rested ? 0 : 1;
      if (n_starts >= 2 && rested) {
        const double gap = branchGap(sets[0], sets[1], kept);
        report.branches_apart += gap > 0.02 ? 1 : 0;
        report.largest_branch_gap_m = std::max(report.largest_branch_gap_m, gap);
      }
      ++kept;
    }
  }
  for (double seconds : busy) report.simulate_s += seconds;
  report.wall_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - begin_all).count();
  return sets;
}

double branchGap(const CableDataset& a, const CableDataset& b, int k) {
  if (a.particles != b.particles || a.samples() != b.samples() || k < 0 || k >= a.samples() ||
      a.inputs.col(k) != b.inputs.col(k)) {
    throw std::invalid_argument("the two datasets are not of the same inputs and particles");
  }
  return (a.chains[k] - b.chains[k]).colwise().norm().maxCoeff();
}

void writeDataset(const std::filesystem::path& file, const CableDataset& data) {
  text_file::writeAtomically(file, [&](std::ostream& out) {
    out << kMagic << " " << kVersion << "\n"
        << "robot " << data.robot << "\n"
        << "cable " << data.cable << "\n"
        << "inputs";
    for (const std::string& name : data.input_names) out << " " << name;
    out << "\nstart " << startBowName(data.start) << "\nparticles " << data.particles << "\nnodes " << data.nodes << "\nseed " << data.seed
        << "\nsamples " << data.samples() << "\n";
    out << std::setprecision(17);
    for (int k = 0; k < data.samples(); ++k) {
      for (Eigen::Index i = 0; i < data.inputs.rows(); ++i) out << data.inputs(i, k) << " ";
      out << int{data.rested[k]} << " " << data.frames[k];
      for (const Eigen::Matrix3Xd* points : {&data.chains[k], &data.residuals[k]}) {
        for (Eigen::Index c = 0; c < points->cols(); ++c) {
          out << " " << (*points)(0, c) << " " << (*points)(1, c) << " " << (*points)(2, c);
        }
      }
      out << "\n";
    }
  });
}

CableDataset readDataset(const std::filesystem::path& file) {
  std::ifstream in(file);
  if (!in) throw CableFileError("cannot read cable data " + file.string());
  text_file::LineReader reader(in, file);
  const int version = reader.value<int>(kMagic);
  if (version != 1 && version != kVersion) {
    reader.fail("unsupported cable data version (this build reads versions 1 and 2)");
  }
  CableDataset data;
  data.robot = reader.value<std::string>("robot");
  data.cable = reader.value<std::string>("cable");
  {
    std::istringstream fields = reader.next("inputs");
    for (std::string name; fields >> name;) data.input_names.push_back(name);
    if (data.input_names.empty()) reader.fail("'inputs' names no joint");
  }
  if (version >= 2) {
    const std::string start = reader.value<std::string>("start");
    if (start != "down" && start != "up") reader.fail("start must be down or up");
    data.start = start == "down" ? StartBow::kDown : StartBow::kUp;
  }
  data.particles = reader.value<int>("particles");
  data.nodes = reader.value<int>("nodes");
  data.seed = reader.value<std::uint64_t>("seed");
  const int samples = reader.value<int>("samples");
  // Bounded before anything is allocated for them: a damaged header must not exhaust memory.
  if (data.particles < 3 || data.particles > 10'000 || data.nodes < 3 || data.nodes > 64 ||
      samples < 0 || samples > 10'000'000) {
    reader.fail("expected particles 3..10000, nodes 3..64 and samples 0..10000000");
  }
  const int n_in = static_cast<int>(data.input_names.size());
  data.inputs.resize(n_in, samples);
  data.chains.resize(samples);
  data.residuals.resize(samples);
  data.frames.resize(samples);
  data.rested.resize(samples);
  const std::size_t numbers =
      static_cast<std::size_t>(n_in + 2 + 3 * data.particles + 3 * (data.nodes - 2));
  for (int k = 0; k < samples; ++k) {
    std::istringstream fields = reader.plain();
    const std::vector<double> v =
        reader.values<double>(fields, numbers, "sample " + std::to_string(k + 1));
    std::size_t at = 0;
    for (int i = 0; i < n_in; ++i) data.inputs(i, k) = v[at++];
    data.rested[k] = v[at++] != 0.0;
    data.frames[k] = static_cast<int>(v[at++]);
    data.chains[k].resize(3, data.particles);
    for (int c = 0; c < data.particles; ++c) {
      for (int r = 0; r < 3; ++r) data.chains[k](r, c) = v[at++];
    }
    data.residuals[k].resize(3, data.nodes - 2);
    for (int c = 0; c < data.nodes - 2; ++c) {
      for (int r = 0; r < 3; ++r) data.residuals[k](r, c) = v[at++];
    }
  }
  return data;
}

std::string fileFingerprint(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw CableFileError("cannot read " + file.string());
  std::uint64_t hash = 0xcbf29ce484222325ULL;
  char buffer[1 << 16];
  while (in.read(buffer, sizeof buffer) || in.gcount() > 0) {
    for (std::streamsize i = 0; i < in.gcount(); ++i) {
      hash ^= static_cast<unsigned char>(buffer[i]);
      hash *= 0x100000001b3ULL;
    }
  }
  char text[32];
  std::snprintf(text, sizeof text, "fnv1a64:%016llx", static_cast<unsigned long long>(hash));
  return text;
}

}  // namespace cast::cable
