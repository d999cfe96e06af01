#include "deimos/record/ontology.h"

#include <algorithm>
#include <map>

namespace deimos::record::internal {

namespace {

// The super-classes and super-properties KnowRob matches on. Its queries ask `o*` (an rdf:type
// triple's class and every class above it) and `p*` (the property and every one above it); it
// fills them when it is told a triple, but a NEEM restored from files is queried as stored.
// Direct parents, from SOMA 1.2.0 (SOMA-ACT.owl) and DUL 3.32. Of the roles only the DUL part
// is listed (SOMA's role classes between them and dul:Role are left out, not guessed).
struct Edge {
  const char* child;
  const char* parent;  // "dul:..." or "soma:..."
};

constexpr Edge kParents[] = {
    // classes
    {"dul:Event", "dul:Entity"},
    {"dul:Action", "dul:Event"},
    {"soma:PhysicalAction", "dul:Action"},
    {"dul:Object", "dul:Entity"},
    {"dul:SocialObject", "dul:Object"},
    {"dul:Concept", "dul:SocialObject"},
    {"dul:EventType", "dul:Concept"},
    {"dul:Task", "dul:EventType"},
    {"soma:PhysicalTask", "dul:Task"},
    {"soma:Manipulating", "soma:PhysicalTask"},
    {"soma:Grasping", "soma:Manipulating"},
    {"soma:PickingUp", "soma:Manipulating"},
    {"soma:Releasing", "soma:Manipulating"},
    {"soma:Placing", "soma:PhysicalTask"},
    {"soma:ModifyingPhysicalObject", "soma:PhysicalTask"},
    {"soma:Transporting", "soma:ModifyingPhysicalObject"},
    {"dul:Role", "dul:Concept"},
    {"soma:AgentRole", "dul:Role"},
    {"soma:Patient", "dul:Role"},
    {"soma:Origin", "dul:Role"},
    {"soma:Destination", "dul:Role"},
    {"dul:Situation", "dul:Entity"},
    {"soma:Episode", "dul:Situation"},
    {"dul:Abstract", "dul:Entity"},
    {"dul:Region", "dul:Abstract"},
    {"dul:TimeInterval", "dul:Region"},
    {"dul:PhysicalObject", "dul:Object"},
    {"dul:Agent", "dul:Object"},
    {"dul:PhysicalAgent", "dul:Agent"},
    {"dul:PhysicalAgent", "dul:PhysicalObject"},
    // properties
    {"dul:hasParticipant", "dul:associatedWith"},
    {"dul:involvesAgent", "dul:hasParticipant"},
    {"soma:isPerformedBy", "dul:involvesAgent"},
    {"dul:isClassifiedBy", "dul:associatedWith"},
    {"dul:executesTask", "dul:isClassifiedBy"},
    {"dul:hasRole", "dul:isClassifiedBy"},
    {"dul:isRelatedToConcept", "dul:associatedWith"},
    {"dul:isTaskOf", "dul:isRelatedToConcept"},
    {"dul:isSettingFor", "dul:associatedWith"},
    {"dul:includesEvent", "dul:isSettingFor"},
    {"dul:includesAction", "dul:includesEvent"},
    {"dul:hasConstituent", "dul:associatedWith"},
    {"dul:hasRegion", "dul:associatedWith"},
    {"dul:hasTimeInterval", "dul:hasRegion"},
};

const std::map<std::string, std::vector<std::string>>& Parents() {
  static const auto* parents = [] {
    auto iri = [](const std::string& q) { return (q.starts_with("dul:") ? kDul : kSoma) + q.substr(q.find(':') + 1); };
    auto* out = new std::map<std::string, std::vector<std::string>>();
    for (const Edge& e : kParents) (*out)[iri(e.child)].push_back(iri(e.parent));
    return out;
  }();
  return *parents;
}

}  // namespace

// `iri` and everything above it, nearest first, each once.
std::vector<std::string> WithAncestors(const std::string& iri) {
  std::vector<std::string> out = {iri};
  for (size_t k = 0; k < out.size(); ++k) {
    auto it = Parents().find(out[k]);
    if (it == Parents().end()) continue;
    for (const std::string& p : it->second) {
      if (std::find(out.begin(), out.end(), p) == out.end()) out.push_back(p);
    }
  }
  return out;
}

}  // namespace deimos::record::internal
