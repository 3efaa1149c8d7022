#pragma once
// A presentation steps through a scene file's bookmarks (named scene states: camera, and per
// object transfer function, opacity, clip planes, visibility) with animated transitions: the
// teaching tour of Grimm et al. 2004, section 4. It is played like an animation: its tracks are
// ordinary animation tracks (animation.h) keyed at "step time" tau, tau = 0 being the scene as the
// file writes it and tau = i + 1 bookmark i's state; keyTime() maps seconds to tau, easing each
// transition and holding between them. So what a frame of an animation reuses (bricks, octrees,
// visibility per transfer function) a presentation reuses too.
// Scene files hold it under "presentation" (docs/scene-format.md); no I/O here.
#include <string>
#include <vector>

#include "vobj/render/scene/animation.h"
#include "vobj/render/scene/scene.h"

namespace vobj::render {

struct PresentationStep {
  std::string bookmark;      // the name of a bookmark of the scene
  double transitionS = 1.5;  // seconds from the state before to this bookmark's (the first step: 0)
  double holdS = 2.0;        // seconds the bookmark's state is shown before the next step
};

struct Presentation {
  std::vector<PresentationStep> steps;
  bool smooth = true;  // transitions ease in and out (smoothstep); false: linear
  double fps = 25.0;   // frames per second of `vobj animate` when it gives none
  // Built with the scene: one key per step and property at tau = 0 (the scene) ... steps.size().
  Animation tracks;

  bool empty() const { return steps.empty(); }
  double length() const;                         // seconds: every transition and hold
  int frameCount(double framesPerSecond) const;  // as Animation::frameCount
  // Step time tau at t seconds: i + ease(u) during step i's transition (u from 0 to 1), i + 1 while
  // it holds; 0 before, steps.size() after.
  double keyTime(double t) const;
  // The step shown at t: the last one whose transition has begun (0 before the first).
  int stepAt(double t) const;
  // Seconds at which step i's transition begins (length() for i = steps.size()).
  double stepStart(int i) const;
};

// The scene at t seconds of the presentation.
Scene presentationAt(const Scene& base, const Presentation& presentation, double t);

}  // namespace vobj::render
