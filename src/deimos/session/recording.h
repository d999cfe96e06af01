#pragma once
/// @file
/// A session's ticks as the record module's plain data: the episode's metadata, one frame per
/// tick, the tick's events (mapping and world).

#include <string>
#include <vector>

#include "deimos/record/episode.h"
#include "deimos/session/session.h"

namespace deimos::session {

/// The episode's metadata for this session (names in the orders the frames use).
record::EpisodeInfo EpisodeInfoOf(const Session& session, const std::string& task, const std::string& software);

/// The frame of the last tick, with the input the mapping saw.
record::Frame FrameOf(const Session& session, const embody::OperatorInput& input);

/// The events of the last tick, mapping first.
std::vector<record::EventRecord> EventsOf(const Session& session);

/// Flattened OperatorInput (37 numbers; docs/recording.md).
std::vector<double> FlattenInput(const embody::OperatorInput& input);

}  // namespace deimos::session
