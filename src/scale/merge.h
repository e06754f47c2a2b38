// Merging what the members of a job rendered alone into the job's one film.
//
// Each member's images are its own estimates of the same image (disjoint random streams,
// scale/streams.h), so the job's image is their mean weighted by the work behind each:
//   - OMC films (pt, lt, ibpt; the selective method's OMC part) by samples per pixel:
//     exactly the sums of all members' film sums over the total sample count;
//   - MMLT films by mutations. Each member normalised its film by its own bootstrap's
//     b_n; the per-length estimates (sums and counts) are pooled first, and each
//     member's direct and indirect layers are brought from its own b to the pooled one
//     (the lengths within a layer keep their weights, as in MmltChains::Gain).
// Every function here is a collective: every member of the team calls it, in the same
// order. For a team of one they change nothing.
#pragma once

#include "scale/team.h"

#include <selmlt/render.h>

#include <vector>

namespace selmlt {

// Replaces each image by the weighted mean over the members (weight: this member's work).
void MergeImages(Team& team, double weight, const std::vector<Image*>& images);

// Pools the per-length estimates of b in `mmlt` (b, its error, b_per_length become the
// job's) and merges the two MMLT layers by `mutations` with the per-member rescaling.
// `num_lengths` is the same on every member (max depth + 2).
void MergeMmlt(Team& team, RenderStats::Mmlt& mmlt, size_t num_lengths, double mutations, Image* direct,
               Image* indirect);

// The job's statistics from the members': counts and rates summed, times the longest,
// acceptance weighted by mutations, the device list; `job` filled in.
void MergeStats(Team& team, RenderStats& stats);

}  // namespace selmlt
