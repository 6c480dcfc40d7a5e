#pragma once
// The Scene in protobuf JSON (the canonical proto3 JSON mapping of fluocast.v1.Scene), for
// `fluocast render --scene FILE` and `--print-scene`. A scene file is complete, as the server
// writes it (Welcome / SceneState / --print-scene); it is validated like a protocol message.
#include <string>
#include <string_view>

#include "core/result.hpp"
#include "core/scene.hpp"

namespace fluocast::session {

// Parses and validates `json` against a dataset with `channel_count` channels. Unknown fields,
// syntax errors and bad values give kInvalidArgument with the parser's reason.
core::Result<core::Scene> scene_from_json(std::string_view json, int channel_count);
// Every field written, defaults included, so the output is a complete, editable scene file.
std::string scene_to_json(const core::Scene& scene, const std::string& dataset_name);

}  // namespace fluocast::session
