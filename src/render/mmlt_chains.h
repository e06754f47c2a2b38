// A population of multiplexed-MLT chains on the device (Hachisuka et al. 2014), the host
// side of kernels/mmlt.cl, kept as an object so that a driver can run it in pieces: the
// MMLT method runs it to the budget in one pass loop; the selective method interleaves
// its passes with an OMC method's, over one bootstrap and one set of chains.
//
//  1. Bootstrap: independent paths, spread evenly over the path lengths the chains
//     render. Their mean target per length is b_n, the normalisation of that length's
//     chains; b = sum of b_n.
//  2. Chains: n_n = round(chains x b_n / b) per length (at least one wherever b_n > 0, so
//     no length that carries light is left out). Each starts from a bootstrap path of its
//     length picked with probability proportional to its target, replayed on the device
//     from the same hash numbers: the start states are distributed as the target (up to
//     the bootstrap's finite size), with no burn-in to discard.
//  3. Mutations, one launch per Mutate() (or, with SELMLT_KERNELS=wavefront, one run of
//     the wavefront's stage kernels: render/mmlt_wavefront.h); every chain of length n splats with
//     b_n / n_n, so the splat film divided by (mutations per chain / pixels) and
//     multiplied by Gain() is the image.
#pragma once

#include "cl/device_calls.h"
#include "render/session.h"

#include <memory>
#include <optional>
#include <vector>

namespace selmlt {

struct MmltConfig {
  int min_length = 1, max_length = 2;  // path segments the chains render
  // Two planes of width x height floats: the importance of indirect paths, then of
  // direct ones (kernels/integrators/mmlt_path.h, mmlt_target).
  cl::Buffer importance;
  cl::Buffer splat_direct, splat_indirect;  // where the chains splat
  // Where the chains of odd index splat, if set: two independent half-images.
  cl::Buffer odd_splat_direct, odd_splat_indirect;
  long chains = 0;                          // population wanted; 0 = 1024 per compute unit
  long bootstrap = 0;                       // at least this many paths; 0 = the default size (below)
  double bootstrap_seconds = 0;             // then go on for this long (bounded by a cap)
  // The default size is 100 paths per chain, at least 100,000. Two bounds keep a small
  // render from paying for a large one's bootstrap (which costs about as much as as many
  // mutations): with a mutation budget, at most expected_mutations paths (a bootstrap no
  // larger than the render); under a time budget, rounds stop once bootstrap_max_seconds
  // have passed. Neither goes below 256 paths per length.
  long expected_mutations = 0;              // the render's mutations, when known (0: unknown)
  // A default-size bootstrap's share of that size (the selective method's trial: a
  // quarter, then the whole one if MMLT is kept), before the bounds above.
  double bootstrap_fraction = 1;
  double bootstrap_max_seconds = 0;         // 0: no time bound
  bool kelemen_mis = false;                 // Kelemen et al.'s combination with the large steps
  // Refine b_n by the chains' large steps (else the bootstrap's b_n stays). The chains
  // were placed in proportion to the bootstrap's estimates, and they move between parts
  // of the image only by accepted large steps; while they have not, a part's image is
  // (its bootstrap share) x (the refined b), so where the bootstrap's b is heavy-tailed
  // the refined one biases the split between parts by the ratio of the two. Measured with
  // the selective method's mask on CornellBox-Sphere (64x64, 512 mutations/px, 6 runs):
  // refined, the easy pixels' MMLT part came out 1.5x too bright and the hard ones 0.74x;
  // with the bootstrap's b, 0.99x and 0.87x (the latter the heavy tail: unbiased over
  // runs, low in most).
  bool refine_b = true;
};

// The importance buffer of MmltConfig from its two planes (each width x height).
cl::Buffer UploadImportance(RenderSession& session, const std::vector<float>& indirect,
                            const std::vector<float>& direct);

// Checks the MMLT options of `settings` (large step, small step, chains, bootstrap,
// light); throws std::invalid_argument naming the option.
void ValidateMmltSettings(const RenderSettings& settings);

class MmltWavefront;

class MmltChains {
 public:
  // Bootstraps, places and starts the chains; fills session.stats.mmlt's b and chain
  // counts. Empty() when no bootstrap path carried light.
  MmltChains(RenderSession& session, const MmltConfig& config);
  ~MmltChains();
  bool Empty() const { return chains_.empty(); }
  // Chains weighted by their duty cycles: mutations per launch / mutations per chain.
  double EffectiveChains() const { return effective_chains_; }
  // One launch of `count` mutations per (full-duty) chain; then b_n is refined by the
  // large steps and the read-back gain updated.
  void Mutate(long count);
  long MutationsPerChain() const { return mutations_per_chain_; }
  // Factors on the direct and indirect splat layers that bring each to the latest b.
  double Gain(int layer) const { return gain_[layer]; }
  double BootstrapSeconds() const { return bootstrap_seconds_; }
  // Acceptance, rejection runs and state checks into session.stats.mmlt.
  void FinishStats();

 private:
  void UpdateNormalisation(bool read_chains);

  struct LengthEstimate {
    double sum = 0, sum2 = 0;
    long count = 0;
    double Mean() const { return count ? sum / double(count) : 0.0; }
    double Variance() const;
  };

  RenderSession& s_;
  MmltConfig cfg_;
  std::vector<LengthEstimate> est_;  // bootstrap estimates per length
  std::vector<MmltChain> chains_;
  std::vector<float> duty_, length_scale_, length_mis_;
  std::vector<double> used_;  // sum over launches of b_n x mutations: what length n has splatted
  cl::Buffer chain_buf_, coords_, scale_buf_, duty_buf_, mis_buf_;
  cl::Program program_;
  cl::Kernel mutate_;
  double effective_chains_ = 0;
  long mutations_per_chain_ = 0;
  double gain_[2] = {1.0, 1.0};
  double bootstrap_seconds_ = 0;
  std::optional<BoundedLaunches> launches_;  // mutation launches over the chains
  // SELMLT_KERNELS=wavefront: the mutations by stage kernels instead (render/mmlt_wavefront.h).
  std::unique_ptr<MmltWavefront> wavefront_;
  int mutations_arg_ = 0;
};

}  // namespace selmlt
