#include "io/ome_metadata.hpp"

#include <tinyxml2.h>

#include <algorithm>
#include <cstring>

#include "io/text_utils.hpp"

namespace fluocast::io {

namespace {

using tinyxml2::XMLElement;

// Element names may carry a namespace prefix ("ome:Pixels").
std::string_view local_name(const XMLElement* e) {
  std::string_view n = e->Name();
  const auto colon = n.find(':');
  return colon == std::string_view::npos ? n : n.substr(colon + 1);
}

const XMLElement* first_child(const XMLElement* parent, std::string_view name) {
  for (auto* c = parent->FirstChildElement(); c; c = c->NextSiblingElement()) {
    if (local_name(c) == name) return c;
  }
  return nullptr;
}

template <typename F>
void for_children(const XMLElement* parent, std::string_view name, F&& f) {
  for (auto* c = parent->FirstChildElement(); c; c = c->NextSiblingElement()) {
    if (local_name(c) == name) f(c);
  }
}

std::optional<std::string_view> attribute(const XMLElement* e, const char* name) {
  const char* v = e->Attribute(name);
  if (!v) return std::nullopt;
  return std::string_view(v);
}

core::Error bad(const std::string& what) { return core::make_error(core::ErrorCode::kCorruptData, "OME-XML: " + what); }

// A length attribute with its unit attribute (default µm), in µm; nullopt when absent or not positive.
core::Result<std::optional<double>> length_um(const XMLElement* e, const char* name, const std::string& unit_name) {
  auto text = attribute(e, name);
  if (!text) return std::optional<double>{};
  auto value = parse_double(*text);
  if (!value) return bad(std::string(name) + " is not a number");
  std::string_view unit = "µm";
  if (auto u = attribute(e, unit_name.c_str())) unit = *u;
  auto factor = micrometres_per_unit(unit);
  if (!factor) return bad(std::string(name) + " has an unknown unit");
  if (*value <= 0.0) return std::optional<double>{};
  return std::optional<double>(*value * *factor);
}

std::optional<double> wavelength_nm(const XMLElement* e, const char* name, const std::string& unit_name) {
  auto value = attribute(e, name) ? parse_double(*attribute(e, name)) : std::nullopt;
  if (!value || *value <= 0.0) return std::nullopt;
  double factor_nm = 1.0;
  if (auto u = attribute(e, unit_name.c_str())) {
    auto um = micrometres_per_unit(*u);
    if (!um) return std::nullopt;
    factor_nm = *um * 1000.0;
  }
  return *value * factor_nm;
}

core::Result<long long> size_attribute(const XMLElement* pixels, const char* name, bool required) {
  auto text = attribute(pixels, name);
  if (!text) {
    if (required) return bad(std::string("Pixels has no ") + name);
    return 1LL;
  }
  auto v = parse_integer(*text);
  if (!v || *v <= 0) return bad(std::string("Pixels ") + name + " must be a positive integer");
  return *v;
}

core::Result<int> nonnegative_int(const XMLElement* e, const char* name, int fallback) {
  auto text = attribute(e, name);
  if (!text) return fallback;
  auto v = parse_integer(*text);
  if (!v || *v < 0 || *v > 1'000'000'000) return bad(std::string("TiffData ") + name + " is invalid");
  return static_cast<int>(*v);
}

}  // namespace

bool looks_like_ome_xml(std::string_view d) {
  const auto head = d.substr(0, 4096);
  return head.find("<OME") != std::string_view::npos || head.find(":OME") != std::string_view::npos;
}

core::Result<OmeMetadata> parse_ome_xml(std::string_view xml) {
  tinyxml2::XMLDocument doc;
  if (doc.Parse(xml.data(), xml.size()) != tinyxml2::XML_SUCCESS) return bad("the document is not well-formed XML");
  const XMLElement* root = doc.RootElement();
  if (!root || local_name(root) != "OME") return bad("the root element is not OME");
  OmeMetadata meta;
  core::Status status;
  for_children(root, "Image", [&](const XMLElement* image_el) {
    if (!status) return;
    OmeImage image;
    if (auto n = attribute(image_el, "Name")) image.name = *n;
    const XMLElement* pixels = first_child(image_el, "Pixels");
    if (!pixels) { status = bad("an Image has no Pixels"); return; }
    auto order = attribute(pixels, "DimensionOrder");
    if (order) image.dimension_order = *order;
    std::string sorted = image.dimension_order;
    std::sort(sorted.begin(), sorted.end());
    if (image.dimension_order.size() != 5 || sorted != "CTXYZ" || image.dimension_order.substr(0, 2) != "XY") {
      status = bad("DimensionOrder must be XY followed by Z, C and T");
      return;
    }
    if (auto t = attribute(pixels, "Type")) image.pixel_type = to_lower(*t);
    struct { const char* name; long long* out; bool required; } sizes[] = {
        {"SizeX", &image.size_x, true}, {"SizeY", &image.size_y, true}, {"SizeZ", &image.size_z, false},
        {"SizeC", &image.size_c, false}, {"SizeT", &image.size_time, false}};
    for (auto& s : sizes) {
      auto v = size_attribute(pixels, s.name, s.required);
      if (!v) { status = v.error(); return; }
      *s.out = v.value();
    }
    struct { const char* name; std::optional<double>* out; } lengths[] = {
        {"PhysicalSizeX", &image.physical_x_um}, {"PhysicalSizeY", &image.physical_y_um},
        {"PhysicalSizeZ", &image.physical_z_um}};
    for (auto& l : lengths) {
      auto v = length_um(pixels, l.name, std::string(l.name) + "Unit");
      if (!v) { status = v.error(); return; }
      *l.out = v.value();
    }
    if (auto ti = attribute(pixels, "TimeIncrement")) {
      auto v = parse_double(*ti);
      const std::string unit = attribute(pixels, "TimeIncrementUnit") ? std::string(*attribute(pixels, "TimeIncrementUnit")) : "s";
      const double factor = unit == "ms" ? 1e-3 : unit == "min" ? 60.0 : unit == "h" ? 3600.0 : 1.0;
      if (v && *v > 0.0) image.time_increment_s = *v * factor;
    }
    for_children(pixels, "Channel", [&](const XMLElement* ch) {
      OmeChannel c;
      if (auto n = attribute(ch, "Name")) c.name = *n;
      c.excitation_nm = wavelength_nm(ch, "ExcitationWavelength", "ExcitationWavelengthUnit");
      c.emission_nm = wavelength_nm(ch, "EmissionWavelength", "EmissionWavelengthUnit");
      if (auto color = attribute(ch, "Color")) {
        if (auto v = parse_integer(*color)) c.rgba = static_cast<std::uint32_t>(static_cast<std::int64_t>(*v));
      }
      if (auto spp = attribute(ch, "SamplesPerPixel")) {
        if (auto v = parse_integer(*spp); v && *v > 0 && *v < 1024) c.samples_per_pixel = static_cast<int>(*v);
      }
      image.channels.push_back(std::move(c));
    });
    for_children(pixels, "TiffData", [&](const XMLElement* td) {
      if (!status) return;
      OmeTiffData d;
      d.ifd_given = td->Attribute("IFD") != nullptr;
      auto ifd = nonnegative_int(td, "IFD", 0);
      auto fz = nonnegative_int(td, "FirstZ", 0);
      auto fc = nonnegative_int(td, "FirstC", 0);
      auto ft = nonnegative_int(td, "FirstT", 0);
      for (auto* r : {&ifd, &fz, &fc, &ft}) {
        if (!*r) { status = r->error(); return; }
      }
      d.ifd = ifd.value();
      d.first_z = fz.value();
      d.first_c = fc.value();
      d.first_t = ft.value();
      if (td->Attribute("PlaneCount")) {
        auto pc = nonnegative_int(td, "PlaneCount", 0);
        if (!pc) { status = pc.error(); return; }
        d.plane_count = pc.value();
      }
      if (const XMLElement* uuid = first_child(td, "UUID")) {
        if (auto f = attribute(uuid, "FileName")) d.file_name = *f;
      }
      image.tiff_data.push_back(std::move(d));
    });
    if (!status) return;
    meta.images.push_back(std::move(image));
  });
  if (!status) return status.error();
  if (meta.images.empty()) return bad("no Image element");
  return meta;
}

}  // namespace fluocast::io
