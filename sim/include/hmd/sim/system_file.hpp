// Sequential-system files ("format": "hmdsim.system/1", docs/system-format.md): lenses and schematic
// eyes as ordered surfaces and media. Loading validates everything and throws hmd::InputError.
#pragma once

#include <string>

#include "hmd/optics/system.hpp"
#include "hmd/core/json_reader.hpp"

namespace hmd::sim {

inline constexpr const char* kSystemFormat = "hmdsim.system/1";

optics::System load_system_file(const std::string& path);
/// Reads a system from the object at `pointer` of a document (scene files embed systems this way).
optics::System read_system(const core::JsonDocument& doc, const std::string& pointer);

/// A medium: a catalogue name (string) or an inline model object, at `pointer`.
optics::Medium read_medium(const core::JsonDocument& doc, const std::string& pointer);
/// Empty when `wavelength_nm` is finite, positive and inside every medium's data range; else why not.
std::string wavelength_problem(const optics::System& system, double wavelength_nm);

}  // namespace hmd::sim
