#pragma once
// Animation scripts (T&W90 §1: expressions "within a given time interval and with a specified
// degree of emphasis"): timed events, each an expression, AU, muscle or jaw setting with an
// onset (start -> apex), a hold, and an offset (release -> end). Events blend by summing.
#include <string>
#include <vector>

#include "physface/facs/facs.h"

namespace physface {

enum class Interpolation { linear, smooth };

struct TimelineEvent {
  ControlRequest request;  // exactly one expression, AU, muscle or jaw entry at full weight
  Real start = 0;          // the control begins to rise
  Real apex = 0;           // reaches full weight
  Real release = -1;       // begins to fall (< 0: holds to the end)
  Real end = -1;           // back to zero
  Interpolation interpolation = Interpolation::smooth;
  std::string source;      // file:line, for messages

  /// Weight 0..1 of this event at time t.
  Real weight(Real t) const;
};

struct Timeline {
  std::string source;
  Real duration = 1;       // simulated seconds
  int frame_every = 5;     // simulation steps per output frame (the paper rendered every 5)
  std::vector<TimelineEvent> events;

  /// The blended request at time t (each event scaled by its weight).
  ControlRequest at(Real t) const;
};

}  // namespace physface
