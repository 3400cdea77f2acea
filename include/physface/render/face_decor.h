#pragma once
// Eyes, teeth and mouth cavity drawn with the skin, positioned from the face's feature contours
// as in Waters' face model: rigid parts that the tissue simulation does not move, except that the
// lower teeth and the floor of the mouth cavity turn with the jaw.
#include <array>
#include <string>
#include <vector>

#include "physface/core/status.h"
#include "physface/core/types.h"
#include "physface/mesh/tri_mesh.h"

namespace physface {

/// Rigid props drawn with the face. World units are the mesh's (cm for the default face).
struct FaceDecor {
  bool eyes = false;          // draw both eyeballs
  bool teeth = false;         // draw the upper and lower rows of teeth
  bool mouth_cavity = false;  // draw the dark bowl behind the lips

  // ---- eyes ----
  std::array<Vec3, 2> eye_centre{Vec3::Zero(), Vec3::Zero()};  // [0] subject's right (-x), [1] left
  Real eye_radius = 0;                 // eyeball radius
  Real iris_radius = 0;                // radius of the iris disc, measured across the eyeball surface
  Vec3 gaze = Vec3::UnitZ();           // unit direction both pupils point to (world frame)

  // ---- teeth: each row is a chain of boxes along its arc ----
  std::vector<Vec3> upper_teeth_arc;   // front biting edge of the upper row, ordered -x to +x
  std::vector<Vec3> lower_teeth_arc;   // front biting edge of the lower row, ordered -x to +x
  Real tooth_height = 0;               // crown height: upper teeth extend up, lower teeth down
  Real tooth_depth = 0;                // front-to-back thickness of a tooth

  // ---- mouth cavity: back half of an ellipsoid, open toward the lips ----
  Vec3 cavity_centre = Vec3::Zero();   // centre of the opening (the rim lies in its z plane)
  Vec3 cavity_radii = Vec3::Zero();    // half width (x), half height (y), depth (z) of the bowl

  // ---- jaw: lower teeth and the cavity floor rotate about this hinge ----
  Vec3 jaw_pivot = Vec3::Zero();       // a point on the hinge axis
  Vec3 jaw_axis = Vec3::UnitX();       // unit hinge axis; a positive angle opens the mouth
  Real jaw_angle_deg = 0;              // current jaw rotation, degrees

  /// False (with the reason in *why) when an enabled part has non-finite or non-positive sizes.
  bool is_valid(std::string* why) const;
};

/// Vertex ids of the contours the decor is fitted to (ids into the rest surface's columns).
struct FaceFeatureIds {
  std::vector<Index> right_eye_ring;   // closed eyelid contour of the subject's right eye (-x)
  std::vector<Index> left_eye_ring;    // closed eyelid contour of the subject's left eye (+x)
  std::vector<Index> upper_inner_lip;  // inner-lip contour of the upper lip, corner to corner
  std::vector<Index> lower_inner_lip;  // inner-lip contour of the lower lip, corner to corner
};

/// The contours on the MediaPipe 468-vertex canonical face (ids = OBJ `v` order).
FaceFeatureIds mediapipe_face_feature_ids();

/// Vertex ids of the contours the skin markings are painted from (ids into the rest surface).
struct SkinMarkingIds {
  std::array<std::vector<Index>, 2> brow_upper, brow_lower;  // [0] subject's right, [1] left; lateral to medial
  std::vector<Index> lips_outer_upper, lips_outer_lower;     // corner to corner
  std::vector<Index> lips_inner_upper, lips_inner_lower;     // corner to corner
  std::array<std::vector<Index>, 2> upper_lid;               // lid margin, corner to corner
};

/// The markings' contours on the MediaPipe canonical face.
SkinMarkingIds mediapipe_skin_marking_ids();

/// Colours painted on the skin that carry expression (issue 18): a darker hair band on each brow,
/// the lips' red on the vermilion, and a dark lash line along each upper lid margin. One RGB per
/// surface vertex (3 x n), found at rest in the frontal projection (a vertex inside the brow band,
/// inside the outer lip outline but not inside the mouth opening, or on a lid margin), so the
/// markings move with the skin. Vertices made by refinement are painted by the same tests.
Matrix3X skin_marking_colours(const Matrix3X& rest_surface_vertices, const SkinMarkingIds& ids, const Vec3& skin);

/// The same on a surface that may be refined: the input's vertices by the tests above, and each
/// vertex made by subdivision as the mean of the two it was made between. A refined face then shows
/// the markings of the coarse one (its Gouraud blend at the same points) instead of the staircase
/// the tests draw at the finer spacing (ragged brows and lip edges at refine 1 and 2).
Matrix3X skin_marking_colours(const TriMesh& rest_surface, const SkinMarkingIds& ids, const Vec3& skin);

/// Fits eyes, teeth and mouth cavity to a rest surface (3 x n, +y up, face toward +z):
/// - eyeballs of radius 0.55 x the mean eye width, centred on the line through each ring's
///   centroid along the gaze (+z), about one radius behind it: as far forward as possible while
///   every surface vertex stays 3 % of a radius outside the ball, so it fills the opening without
///   poking through the lids;
/// - two rows of teeth (even count, a gap on the midline) a little behind the inner-lip contour,
///   biting edges just below the lips' midline, continuing past the corners toward the molars;
/// - a dark cavity bowl behind the mouth, inside the skin;
/// - a jaw hinge estimated behind the face, a third of the way from eye to mouth level (copy the
///   model's hinge into jaw_pivot/jaw_axis when the simulation has one).
/// An empty contour turns its part off. Sets *status (if given) and returns an all-off decor when
/// an id is out of range or a contour has fewer than 3 points.
FaceDecor make_face_decor(const Matrix3X& rest_surface_vertices, const FaceFeatureIds& ids,
                          Status* status = nullptr);

/// One rigid part of the decor as a plain triangle mesh, the geometry the renderer draws (for
/// export: `export-rig` writes them beside the skin).
struct DecorPart {
  std::string name;                      // "eyes", "upper_teeth", "lower_teeth" or "mouth_cavity"
  Matrix3X positions, normals, colours;  // 3 x n; unit normals; linear RGB 0..1
  Matrix3Xi triangles;                   // 3 x m, counter-clockwise seen from outside
  bool on_jaw = false;                   // turns about jaw_pivot / jaw_axis (drawn here at angle 0)
};

/// The enabled parts of `decor` at jaw angle 0, in the order above.
std::vector<DecorPart> decor_parts(const FaceDecor& decor);

}  // namespace physface
