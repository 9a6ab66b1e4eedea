#pragma once
// The learned models of one robot's cables as the planner carries them: a lean header (a forward
// declaration and a type) for the headers that pass the models along (the motion scene, the
// optimizer's problem, the workspace, the server's robot catalog) without the network's.

#include <memory>
#include <vector>

namespace cast::cable {

class CableModel;

/// One entry per RobotModel::cables() entry, in that order: the curve cable's model, nullptr for
/// a cable the planner does not predict as a curve (Cable::Model::kEnvelope). loadCableModels'
/// result; shared read-only (std::shared_ptr<const CableModels>) across plans and threads.
using CableModels = std::vector<std::shared_ptr<const CableModel>>;

}  // namespace cast::cable
