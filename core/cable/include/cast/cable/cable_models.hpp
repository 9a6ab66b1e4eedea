#pragma once
// The models of one robot's cables as the planner carries them (learned curves and envelopes): a
// lean header (forward declarations and a struct) for the headers that pass the models along
// (the motion scene, the optimizer's problem, the workspace, the server's robot catalog) without
// the network's.

#include <memory>
#include <vector>

namespace cast::cable {

class CableModel;
struct CableEnvelope;

/// loadCableModels' result; shared read-only (std::shared_ptr<const CableModels>) across plans
/// and threads.
struct CableModels {
  /// One entry per RobotModel::cables() entry, in that order: the curve cable's model, nullptr
  /// for a cable the planner does not predict as a curve (Cable::Model::kEnvelope).
  std::vector<std::shared_ptr<const CableModel>> curves;
  /// Empty (no envelopes), or one entry per RobotModel::cables() entry: the envelope cable's
  /// binned envelope (cable_envelope.hpp), nullptr for a curve cable.
  std::vector<std::shared_ptr<const CableEnvelope>> envelopes;
};

}  // namespace cast::cable
