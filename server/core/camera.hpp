#pragma once
// Orbit camera in world space. World units are micrometres and a dataset's box is centred at the
// origin, so voxel spacing (anisotropy) is honoured by construction.
#include <glm/gtc/quaternion.hpp>
#include <glm/mat4x4.hpp>
#include <glm/vec3.hpp>

namespace fluocast::core {

enum class Projection : std::uint8_t { kOrthographic, kPerspective };

struct Camera {
  glm::dvec3 target{0.0};              // orbit centre (µm)
  glm::dquat orientation{1, 0, 0, 0};  // camera-to-world rotation; camera looks down its -z
  double distance = 100.0;             // eye to target (µm)
  double fov_y_deg = 30.0;             // perspective only
  double ortho_height_um = 100.0;      // visible world height, orthographic only
  Projection projection = Projection::kOrthographic;

  glm::dvec3 eye() const;
  glm::dvec3 forward() const;  // unit view direction
  glm::dvec3 up() const;
  glm::dvec3 right() const;
};

enum class StandardView : std::uint8_t { kTop, kBottom, kFront, kBack, kLeft, kRight };

glm::dmat4 view_matrix(const Camera& camera);
// near/far chosen by the caller from the scene bounds.
glm::dmat4 projection_matrix(const Camera& camera, double aspect, double near_plane, double far_plane);

// A camera looking at a box of `extent_um` (centred at the origin) from a standard direction,
// framed so the whole box is visible with `margin` (1 = tight) at the given aspect ratio.
// kTop looks down +z with image rows following +y and columns +x (pixel (i,j) ~ voxel (i,j)).
Camera standard_camera(StandardView view, glm::dvec3 extent_um, double aspect, Projection projection,
                       double margin = 1.1);

// Interaction: angles in radians, pan in fractions of the view height, zoom as a factor (>1 closer).
void orbit(Camera& camera, double yaw, double pitch);
void pan(Camera& camera, double dx_fraction, double dy_fraction);
void zoom(Camera& camera, double factor);

// Visible world height at the target distance (both projections).
double view_height_at_target(const Camera& camera);

}  // namespace fluocast::core
