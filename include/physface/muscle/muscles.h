#pragma once
// Muscle actuators (T&W90 §4.3) and the jaw hinge. A muscle set is data (assets/muscles/*.toml);
// attach_muscles() compiles it against a built lattice into drive nodes and per-muscle influence
// lists, once. Controls (contractions, jaw angle) then only move targets: apply_controls().
#include <string>
#include <vector>

#include "physface/core/status.h"
#include "physface/model/face_model.h"
#include "physface/sim/sim_state.h"

namespace physface {

enum class MuscleType { linear, sheet, sphincter };
const char* muscle_type_name(MuscleType type);

/// One muscle as authored. Points are in the mesh's units.
struct MuscleSpec {
  std::string name;            // snake_case, subject's side last: zygomatic_major_left
  MuscleType type = MuscleType::linear;
  std::string source;          // "file:line" where it was defined, for messages

  // linear (eq. 6-7): emergence in bone m^e, attachment in tissue m^a, blend radius a_i
  Vec3 emergence = Vec3::Zero();
  Vec3 attachment = Vec3::Zero();
  Real radius = 1.0;           // a_i: cosine blend radius around the attachment
  Real zone_deg = 0;           // Waters' cone half-angle around the muscle axis; 0 = no cone
  Real strength = 0.3;         // s_i: fraction of the muscle vector m_i a full contraction moves

  // sheet: parallel fibres from an attachment line (attachment -> attachment_end) toward the
  // emergence side; `radius` is the fall-off beyond the line ends, `length` the fibre length
  Vec3 attachment_end = Vec3::Zero();
  Real length = 3.0;

  // sphincter: an ellipse around `centre` (semi-axes along x and y of the face frame)
  Vec3 centre = Vec3::Zero();
  Real semi_x = 1.0, semi_y = 1.0;

  bool on_jaw = false;         // emergence moves with the mandible (depressors, mentalis)
};

struct JawSpec {
  bool enabled = false;
  Vec3 pivot = Vec3::Zero();   // a point on the hinge between the temporomandibular joints
  Vec3 axis = Vec3::UnitX();   // hinge axis (normalised on use); positive angles open the mouth
  Real max_deg = 25.0;         // range of jaw rotation [min_deg, max_deg]
  Real min_deg = 0.0;
  std::vector<Index> region;   // surface vertex ids whose bone rotates with the jaw
  Real blend = 1.0;            // within this distance of the region's edge the rotation tapers to 0
};

/// The eyeballs behind the eye openings (fitted to the rings: fit_eyeballs) and their contact with
/// the lids, which lets the lids close over them (AU 43, 45).
struct EyeSpec {
  bool enabled = false;
  std::vector<Index> right_ring, left_ring;  // closed contours of the openings, surface vertex ids
  Real contact_stiffness = 40.0;             // k of the lids' contact (force / cm); 0: no contact
};

struct MuscleSetSpec {
  std::string source;          // file name, for messages
  std::vector<MuscleSpec> muscles;
  JawSpec jaw;
  EyeSpec eyes;
  Real drive_stiffness = 6.0;  // k_d of the zero-length drive springs (force / length)
};

/// The compiled muscle set: which drive nodes each muscle moves and by how much per unit c.
struct MuscleRig {
  std::vector<std::string> names;
  std::vector<MuscleType> types;
  std::vector<Index> adr, num;      // per muscle: range in drive_id / unit_disp
  std::vector<Index> drive_id;      // index into model.drives
  Matrix3X unit_disp;               // (3 x total) target displacement at c = 1 (sum_i c_i b_ij s_i m_i)
  // per drive: the farthest any one muscle takes its target at full contraction. Several muscles
  // on one node sum (eq. 6), but their pull saturates: the summed displacement is capped at this
  // reach, so no combination drags the fascia farther than the strongest muscle alone can.
  std::vector<Real> drive_reach;
  JawSpec jaw;

  Index n_muscles() const { return static_cast<Index>(names.size()); }
  /// -1 if unknown
  Index find(const std::string& name) const;
};

/// Compiles `spec` against `model` (filling model.drives, the jaw fields and the eyes) into `rig`.
/// Fails with a message naming the muscle (and its file:line) for a zero-length muscle, a zone
/// that touches no node, a duplicate name, or jaw region ids outside the mesh.
Status attach_muscles(const MuscleSetSpec& spec, FaceModel& model, MuscleRig& rig);

/// Low-level controls: one contraction per muscle (0..1) and the jaw angle in degrees.
struct Controls {
  std::vector<Real> contraction;  // (n_muscles)
  Real jaw_deg = 0;
};

/// Moves the drive targets (eq. 6) and the prescribed jaw bone nodes to match `controls`.
/// The sum over muscles makes the result independent of muscle order.
void apply_controls(const FaceModel& model, const MuscleRig& rig, const Controls& controls, SimState& state);

/// Rotation of the mandible for a jaw angle (about the hinge), applied to a rest point.
Vec3 jaw_rotate(const JawSpec& jaw, Real jaw_deg, const Vec3& p);

}  // namespace physface
