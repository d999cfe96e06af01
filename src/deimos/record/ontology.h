#pragma once
/// @file
/// The part of SOMA 1.2.0 and DUL 3.32 that the NEEM export writes, as data: each class and
/// property with its direct parents. Internal to record.

#include <string>
#include <vector>

namespace deimos::record::internal {

inline constexpr const char* kDul = "http://www.ontologydesignpatterns.org/ont/dul/DUL.owl#";
inline constexpr const char* kSoma = "http://www.ease-crc.org/ont/SOMA.owl#";

/// `iri` (a full SOMA or DUL IRI) and every class or property above it, nearest first, each once.
std::vector<std::string> WithAncestors(const std::string& iri);

}  // namespace deimos::record::internal
