#pragma once
/// @file
/// Counts heap allocations in a test binary (replaces the global operator new), so tests can
/// prove that a per-frame path does not allocate.

#include <cstddef>

namespace deimos::testing {

/// Number of calls to the global operator new since the program started (all threads).
std::size_t AllocationCount();

}  // namespace deimos::testing
