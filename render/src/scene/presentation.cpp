#include "vobj/render/scene/presentation.h"

#include <algorithm>

#include "vobj/core/error.h"

namespace vobj::render {

double Presentation::length() const {
  double s = 0.0;
  for (const PresentationStep& p : steps) s += p.transitionS + p.holdS;
  return s;
}

int Presentation::frameCount(double framesPerSecond) const {
  Animation a;
  a.duration = length();
  if (a.duration <= 0.0) return 1;
  return a.frameCount(framesPerSecond);
}

double Presentation::keyTime(double t) const {
  double start = 0.0;
  for (std::size_t i = 0; i < steps.size(); ++i) {
    const PresentationStep& p = steps[i];
    if (t < start) return double(i);
    if (t < start + p.transitionS) {
      const double u = std::clamp((t - start) / p.transitionS, 0.0, 1.0);
      return double(i) + (smooth ? u * u * (3.0 - 2.0 * u) : u);
    }
    start += p.transitionS + p.holdS;
  }
  return double(steps.size());
}

int Presentation::stepAt(double t) const {
  double start = 0.0;
  int shown = 0;
  for (std::size_t i = 0; i < steps.size(); ++i) {
    if (t >= start) shown = int(i);
    start += steps[i].transitionS + steps[i].holdS;
  }
  return shown;
}

double Presentation::stepStart(int i) const {
  double start = 0.0;
  for (int k = 0; k < i && k < int(steps.size()); ++k)
    start += steps[std::size_t(k)].transitionS + steps[std::size_t(k)].holdS;
  return start;
}

Scene presentationAt(const Scene& base, const Presentation& presentation, double t) {
  return sceneAt(base, presentation.tracks, presentation.keyTime(t));
}

}  // namespace vobj::render
