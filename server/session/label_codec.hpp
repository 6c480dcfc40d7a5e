#pragma once
// Protocol <-> label translation for issue #8 (the only place where label's plain structs meet
// protobuf). Requests are validated completely here, so a bad message yields an Error and the
// session's label state stays untouched.
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "core/result.hpp"
#include "fluocast/v1/fluocast.pb.h"
#include "label/brainbow.hpp"
#include "label/components.hpp"
#include "label/palette.hpp"
#include "label/tracking.hpp"

namespace fluocast::session {

inline constexpr std::uint32_t kMaxComponentPage = 500;
inline constexpr std::uint32_t kMaxTrackSummaries = 500;
inline constexpr std::size_t kMaxLabelCsvBytes = 8u * 1024u * 1024u;
// A live job may run at most this many merge iterations in all (passes summed): bounds the GPU
// time one request can claim (the thesis settings use 400).
inline constexpr int kMaxLiveIterations = 5000;

enum class LabelPresetUse { kBrainbow, kTracking };

// Preset + optional explicit passes + seed + threshold -> validated label::BrainbowParams.
core::Result<label::BrainbowParams> brainbow_params_from_proto(const fluocast::v1::BrainbowParams& message,
                                                               LabelPresetUse use);

// One page of `table` in the requested order; colours from `colors` (compact IDs).
void component_page_to_proto(const label::ComponentTable& table, const label::ColorTable& colors,
                             fluocast::v1::ComponentSort sort, std::uint32_t offset, std::uint32_t limit,
                             fluocast::v1::ComponentList* out);

void tracks_to_proto(std::span<const label::Track> tracks, std::span<const label::TrackPoint> points,
                     std::span<const label::TrackEvent> events, bool optimal, fluocast::v1::Tracks* out);

// The CSV, cut at the last line end within kMaxLabelCsvBytes when longer (truncated = true).
void csv_to_proto(std::string csv, fluocast::v1::LabelCsv* out);

}  // namespace fluocast::session
