#pragma once
// Small text helpers shared by the metadata parsers and the io messages: numbers, units, natural
// ordering, sizes.
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

namespace fluocast::io {

std::string_view trim(std::string_view s);
std::string to_lower(std::string_view s);
// Whole-string parse (surrounding blanks allowed); nullopt on anything else, NaN or infinity.
std::optional<double> parse_double(std::string_view s);
std::optional<long long> parse_integer(std::string_view s);

// Micrometres per one `unit` ("nm", "um", "µm", "micron", "mm", "cm", "m", "inch", "Å", ...),
// nullopt when the unit is unknown. An empty unit is nullopt too.
std::optional<double> micrometres_per_unit(std::string_view unit);

// Natural order: digit runs compare by value ("z2" < "z10"), other text byte-wise.
bool natural_less(std::string_view a, std::string_view b);

// A voxel size component is usable when finite, positive and not absurdly small/large
// (LSM writes 1e-19 m for "unset").
bool plausible_voxel_um(double um);

// `bytes` rounded up to whole MiB, for messages ("3 MiB").
std::string mib_text(std::uint64_t bytes);

}  // namespace fluocast::io
