#pragma once
// `cast cable simulate` and `cast cable train`: the cable model's data and training;
// `cast cable envelope`: the conservative volume of an enveloped housing (docs/cable.md).

#include <span>
#include <string>

namespace cast::cli {

/// cast cable simulate [--robot bar_lab] --arm GROUP [--samples 4096] [--seed 1] [--nodes 10]
///   [--threads 0] --out FILE
int runCableSimulate(std::span<const std::string> args);

/// cast cable envelope [--robot bar_lab] --arm GROUP [--q6 24] [--directions 96] [--bins 32]
///   [--starts 3] [--spheres 16] [--margin 0.05] [--threads 0] [--out FILE]
int runCableEnvelope(std::span<const std::string> args);

/// cast cable train DATA [--hidden 64,64] [--seed 1] [--out FILE]
int runCableTrain(std::span<const std::string> args);

}  // namespace cast::cli
