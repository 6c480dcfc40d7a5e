#pragma once
// Protocol <-> core translation, the only place where protobuf scene types meet core's plain
// structs. Every *_from_proto validates the complete result (core::validate), so a bad message
// yields an Error and the caller's scene stays untouched. Enum fields left UNSPECIFIED keep the
// current value.
#include <cstdint>
#include <string>
#include <vector>

#include "core/camera.hpp"
#include "core/dataset.hpp"
#include "core/result.hpp"
#include "core/scene.hpp"
#include "fluocast/v1/fluocast.pb.h"

namespace fluocast::session {

core::Result<core::Camera> camera_from_proto(const fluocast::v1::Camera& message, const core::Camera& current);
void camera_to_proto(const core::Camera& camera, std::uint32_t view_id, fluocast::v1::Camera* out);

core::Result<core::ChannelParams> channel_params_from_proto(const fluocast::v1::ChannelParams& message);
void channel_params_to_proto(const core::ChannelParams& params, fluocast::v1::ChannelParams* out);

core::Result<core::ViewParams> view_params_from_proto(const fluocast::v1::ViewParams& message,
                                                      const core::ViewParams& current);
void view_params_to_proto(const core::ViewParams& params, std::uint32_t view_id, fluocast::v1::ViewParams* out);

void scene_to_proto(const core::Scene& scene, const std::string& dataset_name, fluocast::v1::Scene* out);
// For saved sessions: the channel count must match the dataset's.
core::Result<core::Scene> scene_from_proto(const fluocast::v1::Scene& message, int channel_count);

// SPEC §3 groups, validated against `channel_count` as a whole.
core::Result<std::vector<core::ChannelGroup>> groups_from_proto(
    const google::protobuf::RepeatedPtrField<fluocast::v1::ChannelGroup>& groups, int channel_count);
void groups_to_proto(const std::vector<core::ChannelGroup>& groups,
                     google::protobuf::RepeatedPtrField<fluocast::v1::ChannelGroup>* out);
// Playback: fps 0 keeps `current`'s rate; the result is validated (fps 0.1..60).
core::Result<core::PlaybackParams> playback_from_proto(const fluocast::v1::Playback& message,
                                                       const core::PlaybackParams& current);
void playback_to_proto(const core::PlaybackParams& playback, fluocast::v1::Playback* out);

void dataset_info_to_proto(const core::DatasetInfo& info, fluocast::v1::DatasetInfo* out);

}  // namespace fluocast::session
