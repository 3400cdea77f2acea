#pragma once
// The Expression and Control levels (T&W90 §1, §4.2-4.3): FACS action units map to weighted muscle
// contractions; the six canonical expressions are combinations of action units, executed with an
// emphasis and over onset / apex / offset times; several blend by summing.
#include <optional>
#include <string>
#include <vector>

#include "physface/core/status.h"
#include "physface/muscle/muscles.h"

namespace physface {

struct MuscleWeight {
  Index muscle = -1;   // index in the MuscleRig
  Real weight = 0;
};

struct ActionUnit {
  int id = 0;
  std::string name;                  // "Lip corner puller"
  std::vector<MuscleWeight> muscles;
  Real jaw_deg = 0;                  // jaw rotation at intensity 1 (AU 25/26/27)
};

struct AuWeight {
  int au = 0;
  Real intensity = 0;
};

struct ExpressionDef {
  std::string name;                  // "happiness"
  std::string prototype;             // the FACS prototype it follows, e.g. "6+12+25"
  std::vector<AuWeight> aus;
  std::vector<MuscleWeight> muscles; // extra direct contractions
  Real jaw_deg = 0;
};

struct FacsTable {
  std::string source;
  std::vector<ActionUnit> aus;
  std::vector<ExpressionDef> expressions;
  std::vector<std::pair<int, std::string>> unexpressed;  // AUs without actuators, and why

  const ActionUnit* find_au(int id) const;
  const ExpressionDef* find_expression(const std::string& name) const;
  std::string au_list() const;          // "1, 2, 4, ..."
  std::string expression_list() const;  // "anger, disgust, ..."
};

/// What a command line or a script asks for, before it is resolved to contractions.
struct ControlRequest {
  struct Expr { std::string name; Real emphasis = 1; };
  struct Au { int id = 0; Real intensity = 1; };
  struct Muscle { std::string name; Real value = 0; };
  std::vector<Expr> expressions;
  std::vector<Au> aus;
  std::vector<Muscle> muscles;
  std::optional<Real> jaw_deg;
  bool empty() const { return expressions.empty() && aus.empty() && muscles.empty() && !jaw_deg; }
};

constexpr Real kMaxEmphasis = 2.0;
constexpr Real kMaxIntensity = 2.0;

/// Parses "NAME[:EMPHASIS]", "N[:INTENSITY]", "NAME=C" (the CLI forms). Range errors are errors.
Status parse_expression_arg(const std::string& text, ControlRequest::Expr* out);
Status parse_au_arg(const std::string& text, ControlRequest::Au* out);
Status parse_muscle_arg(const std::string& text, ControlRequest::Muscle* out);

/// Resolves names and sums every contribution (order-independent): each muscle's contraction is
/// the sum over expressions (times emphasis), AUs (times intensity) and direct values, saturated at
/// 1 (a muscle cannot contract more than fully); the jaw likewise, within the jaw's range.
/// Unknown names and out-of-range inputs are errors listing what is valid.
Status resolve_controls(const MuscleRig& rig, const FacsTable& facs, const ControlRequest& request, Controls* out);

}  // namespace physface
