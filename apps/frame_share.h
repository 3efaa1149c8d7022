// How `vobj animate` shares its frames among processes: under `mpirun -np N` (Open MPI, when the
// build found it) each of the N ranks renders every N-th frame and rank 0 gathers the per-frame
// statistics, encodes the video and prints the summary. Without mpirun, or in a build without MPI,
// there is one process that does everything. The MPI calls stay in frame_share.cpp.
#pragma once

#include <string>

namespace vobj::cli {

class FrameShare {
 public:
  // Initialises MPI only when the process was started by mpirun (its environment says so), so a
  // plain `vobj animate` never touches MPI.
  FrameShare();
  ~FrameShare();
  FrameShare(const FrameShare&) = delete;
  FrameShare& operator=(const FrameShare&) = delete;

  int rank() const { return rank_; }
  int size() const { return size_; }
  bool leader() const { return rank_ == 0; }
  // Processes on this machine, for splitting its cores among them.
  int localSize() const { return localSize_; }
  // Collective: true when every rank says ok. Every rank must call it the same number of times;
  // a rank that failed still calls it, so none waits forever.
  bool allOk(bool ok) const;
  // Collective: every rank's text, concatenated in rank order, on rank 0 ("" elsewhere).
  std::string gather(const std::string& mine) const;
  // "Open MPI 4.1.4" (the library's version string), or "" in a build without MPI.
  static std::string library();

 private:
  int rank_ = 0, size_ = 1, localSize_ = 1;
  bool initialised_ = false;
};

}  // namespace vobj::cli
