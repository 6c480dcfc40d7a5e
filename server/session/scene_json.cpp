#include "session/scene_json.hpp"

#include <google/protobuf/util/json_util.h>

#include "fluocast/v1/fluocast.pb.h"
#include "session/scene_codec.hpp"

namespace fluocast::session {

core::Result<core::Scene> scene_from_json(std::string_view json, int channel_count) {
  fluocast::v1::Scene message;
  google::protobuf::util::JsonParseOptions options;
  options.ignore_unknown_fields = false;  // a misspelt field must not be silently ignored
  const auto status = google::protobuf::util::JsonStringToMessage(
      google::protobuf::StringPiece(json.data(), json.size()), &message, options);
  if (!status.ok()) {
    return core::make_error(core::ErrorCode::kInvalidArgument, "scene JSON: " + std::string(status.message()));
  }
  auto scene = scene_from_proto(message, channel_count);
  if (!scene) return core::make_error(core::ErrorCode::kInvalidArgument, "scene JSON: " + scene.error().message);
  return scene;
}

std::string scene_to_json(const core::Scene& scene, const std::string& dataset_name) {
  fluocast::v1::Scene message;
  scene_to_proto(scene, dataset_name, &message);
  google::protobuf::util::JsonPrintOptions options;
  options.add_whitespace = true;
  options.always_print_primitive_fields = true;
  options.preserve_proto_field_names = true;
  std::string out;
  (void)google::protobuf::util::MessageToJsonString(message, &out, options);
  return out;
}

}  // namespace fluocast::session
