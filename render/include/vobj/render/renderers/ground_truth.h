#pragma once
// The ground truth of the renderers' optical model: the emission-absorption integral that their
// sampled march approximates, computed in double precision along every ray, written for clarity
// rather than speed. `vobj bench accuracy` measures each renderer configuration against it.
//
// The model is the renderers' own (kernels/shading.h), taken to the limit of an infinitely small step:
// - each visible object exists on the exact interval where the ray is inside its voxel box
//   [-0.5, n - 0.5]^3 and inside every clip plane (no sample grid);
// - its value is the trilinear reconstruction of the stored voxels (indices clamped), rescaled;
//   its region is the label of the nearest voxel; its colour and opacity are the region's
//   transfer function, evaluated exactly (piecewise linear, no table);
// - an opacity alpha over the opacity unit u is the extinction sigma = -ln(1 - alpha) / u, so a
//   slab of constant alpha and thickness L transmits (1 - alpha)^(L / u), as the renderers'
//   opacity correction makes every step transmit;
// - shaded colour is the same Blinn-Phong of the same gradient (central differences of the
//   reconstruction one voxel either side), in double;
// - where objects overlap, extinctions add and emissions add (the limit of compositing every
//   object at each sample);
// - no early ray termination.
// Along a ray the integral is split where the integrand is not smooth: object interval ends, cell
// faces (where the trilinear polynomial changes), label boundaries, and every crossing of a
// transfer-function breakpoint (found exactly on the cubic the reconstruction is inside a cell).
// Between those the integrand is smooth and adaptive Gauss-Legendre quadrature converges fast.
#include <cstdint>

#include <glm/glm.hpp>

#include "vobj/render/image/image.h"
#include "vobj/render/kernels/shading.h"
#include "vobj/render/renderers/render_stats.h"
#include "vobj/render/scene/scene.h"

namespace vobj::render {

struct GroundTruthSettings {
  // Absolute error allowed on each premultiplied channel and on the transmittance, per ray.
  double tolerance = 1e-7;
  int maxDepth = 30;  // bisections of one smooth piece at most
};

struct GroundTruthStats {
  std::uint64_t pieces = 0;       // smooth pieces integrated
  std::uint64_t evaluations = 0;  // integrand evaluations
};

// Premultiplied RGBA the ray gathers (alpha = 1 - transmittance), background not included.
glm::dvec4 groundTruthRay(const Scene& scene, const Ray& ray, const GroundTruthSettings& settings = {},
                          GroundTruthStats* stats = nullptr);

// Every pixel of the scene's camera and settings (width, height, opacity unit; the step is not
// used). Throws what the renderers throw for an invalid scene (validate.h).
Image renderGroundTruth(const Scene& scene, const GroundTruthSettings& settings = {},
                        GroundTruthStats* stats = nullptr);

}  // namespace vobj::render
