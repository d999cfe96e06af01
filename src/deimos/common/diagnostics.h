#pragma once
/// @file
/// Diagnostics: the sink for warnings and errors found while reading untrusted input.
/// Callers pass one in; nothing in Deimos prints diagnostics to stderr by itself.

#include <string>
#include <string_view>
#include <vector>

namespace deimos {

enum class Severity { kInfo, kWarning, kError };

/// "info", "warning" or "error".
std::string_view ToString(Severity severity);

/// One finding. `message` is complete and self-contained, location first
/// (`robot.urdf:12: joint 'elbow' has a zero axis`); `file` and `line` repeat the location
/// for programs (line 0 = unknown).
struct Diagnostic {
  Severity severity = Severity::kWarning;
  std::string message;
  std::string file;
  int line = 0;
  /// For a warning about input that other tools accept and that was repaired rather than
  /// refused: what was done instead (`the mimic is ignored`); empty otherwise.
  std::string repair;
};

/// An ordered collection of diagnostics. Not thread-safe; one per operation.
class Diagnostics {
 public:
  /// Adds a finding; `text` is prefixed with `file:line: ` (or `file: ` when line is 0,
  /// nothing when file is empty).
  void Report(Severity severity, std::string_view file, int line, std::string_view text);
  void Warning(std::string_view file, int line, std::string_view text) {
    Report(Severity::kWarning, file, line, text);
  }
  /// A warning about input that was repaired: `text` says what is odd, `repair` what was done
  /// (the message is `text: repair`).
  void Repaired(std::string_view file, int line, std::string_view text, std::string_view repair);
  void Error(std::string_view file, int line, std::string_view text) {
    Report(Severity::kError, file, line, text);
  }

  const std::vector<Diagnostic>& entries() const { return entries_; }
  /// Number of entries of `severity`.
  int Count(Severity severity) const;
  bool has_errors() const { return Count(Severity::kError) > 0; }
  bool empty() const { return entries_.empty(); }
  /// Appends every entry of `other`.
  void Merge(const Diagnostics& other);
  /// All messages of at least `min` severity, one per line, prefixed "warning: "/"error: ".
  std::string Format(Severity min = Severity::kInfo) const;
  /// The messages of the errors joined by newlines (empty when there is none).
  std::string ErrorText() const;

 private:
  std::vector<Diagnostic> entries_;
};

/// `file:line: ` / `file: ` / `` as Diagnostics::Report would prefix a message.
std::string Location(std::string_view file, int line);

}  // namespace deimos
