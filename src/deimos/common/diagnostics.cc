#include "deimos/common/diagnostics.h"

#include <algorithm>

namespace deimos {

std::string_view ToString(Severity severity) {
  switch (severity) {
    case Severity::kInfo: return "info";
    case Severity::kWarning: return "warning";
    case Severity::kError: return "error";
  }
  return "unknown";
}

std::string Location(std::string_view file, int line) {
  if (file.empty()) return {};
  std::string out(file);
  if (line > 0) out += ":" + std::to_string(line);
  out += ": ";
  return out;
}

void Diagnostics::Report(Severity severity, std::string_view file, int line, std::string_view text) {
  entries_.push_back({severity, Location(file, line) + std::string(text), std::string(file), line});
}

void Diagnostics::Repaired(std::string_view file, int line, std::string_view text, std::string_view repair) {
  entries_.push_back({Severity::kWarning, Location(file, line) + std::string(text) + ": " + std::string(repair),
                      std::string(file), line, std::string(repair)});
}

int Diagnostics::Count(Severity severity) const {
  return static_cast<int>(std::count_if(entries_.begin(), entries_.end(),
                                        [&](const Diagnostic& d) { return d.severity == severity; }));
}

void Diagnostics::Merge(const Diagnostics& other) {
  entries_.insert(entries_.end(), other.entries_.begin(), other.entries_.end());
}

std::string Diagnostics::Format(Severity min) const {
  std::string out;
  for (const Diagnostic& d : entries_) {
    if (d.severity < min) continue;
    out += std::string(ToString(d.severity)) + ": " + d.message + "\n";
  }
  return out;
}

std::string Diagnostics::ErrorText() const {
  std::string out;
  for (const Diagnostic& d : entries_) {
    if (d.severity != Severity::kError) continue;
    if (!out.empty()) out += "\n";
    out += d.message;
  }
  return out;
}

}  // namespace deimos
