#include "scale/team.h"

#include <atomic>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <mutex>
#include <stdexcept>

#include <unistd.h>

#ifdef SELMLT_WITH_MPI
#include <mpi.h>
#endif

namespace selmlt {

namespace {
MpiWorld g_world;
}

bool BuiltWithMpi() {
#ifdef SELMLT_WITH_MPI
  return true;
#else
  return false;
#endif
}

const MpiWorld& InitMpi(int* argc, char*** argv) {
  char host[256] = {0};
  ::gethostname(host, sizeof host - 1);
  g_world.host = host;
#ifdef SELMLT_WITH_MPI
  // Only under a launcher: a plain `selmlt render` must not need an MPI runtime's set-up
  // (Open MPI's singleton start spawns a daemon).
  const bool launched = std::getenv("OMPI_COMM_WORLD_SIZE") || std::getenv("PMI_SIZE") || std::getenv("PMIX_RANK");
  if (launched) {
    int provided = 0;
    MPI_Init_thread(argc, argv, MPI_THREAD_SERIALIZED, &provided);
    if (provided < MPI_THREAD_SERIALIZED) {
      std::fprintf(stderr, "error: the MPI library gives no MPI_THREAD_SERIALIZED support\n");
      MPI_Abort(MPI_COMM_WORLD, 1);
    }
    MPI_Comm_rank(MPI_COMM_WORLD, &g_world.rank);
    MPI_Comm_size(MPI_COMM_WORLD, &g_world.ranks);
    g_world.active = true;
  }
#else
  (void)argc;
  (void)argv;
#endif
  return g_world;
}

const MpiWorld& World() { return g_world; }

void FinalizeMpi() {
#ifdef SELMLT_WITH_MPI
  if (g_world.active) {
    MPI_Finalize();
    g_world.active = false;
  }
#endif
}

void AbortMpi(int code) {
#ifdef SELMLT_WITH_MPI
  if (g_world.active) MPI_Abort(MPI_COMM_WORLD, code);
#else
  (void)code;
#endif
}

class TeamHub {
 public:
  explicit TeamHub(int local) : local_members(local), members(local), alive_(local) {
#ifdef SELMLT_WITH_MPI
    if (g_world.active) {
      // Every rank's member count, to number the members of the whole job.
      std::vector<int> counts(g_world.ranks, 0);
      MPI_Allgather(&local, 1, MPI_INT, counts.data(), 1, MPI_INT, MPI_COMM_WORLD);
      members = 0;
      for (int r = 0; r < g_world.ranks; ++r) {
        if (r == g_world.rank) first_member = members;
        members += counts[r];
      }
    }
#endif
  }

  void SumAll(std::vector<double>& v) {
    std::unique_lock<std::mutex> lk(m_);
    if (arrived_ == 0) {
      acc_ = v;
    } else {
      if (acc_.size() != v.size())
        throw std::logic_error("team collective of " + std::to_string(v.size()) + " values met one of " +
                               std::to_string(acc_.size()));
      for (size_t i = 0; i < v.size(); ++i) acc_[i] += v[i];
    }
    ++arrived_;
    const long gen = generation_;
    if (arrived_ == alive_) {
      Complete();
    } else {
      cv_.wait(lk, [&] { return generation_ != gen; });
    }
    v = result_;
  }

  void Leave() {
    std::unique_lock<std::mutex> lk(m_);
    --alive_;
    if (arrived_ > 0 && arrived_ == alive_) Complete();
    if (alive_ == 0) ServeAsZombie();
  }

  void Finish() {
    std::unique_lock<std::mutex> lk(m_);
    if (finished_) return;
    finished_ = true;
#ifdef SELMLT_WITH_MPI
    if (g_world.active) {
      int hdr[3] = {0, 1, 1}, out[3];
      MPI_Allreduce(hdr, out, 3, MPI_INT, MPI_MAX, MPI_COMM_WORLD);
    }
#endif
  }

  const int local_members;
  int first_member = 0, members;
  std::atomic<int> leader{0};

 private:
  // With the lock held: the local sum is in acc_; adds the other ranks' and wakes all.
  void Complete() {
    result_.swap(acc_);
    acc_.clear();
#ifdef SELMLT_WITH_MPI
    if (g_world.active) {
      // Header {length, finishing, alive}, then the data: a process with no member left
      // sends {0, 0, 0} and learns the length from the maximum.
      int hdr[3] = {int(result_.size()), 0, 1}, out[3];
      MPI_Allreduce(hdr, out, 3, MPI_INT, MPI_MAX, MPI_COMM_WORLD);
      if (out[0] != hdr[0] || out[1]) {
        std::fprintf(stderr, "error: rank %d: the ranks disagree on a collective (%d values against %d)\n",
                     g_world.rank, hdr[0], out[0]);
        MPI_Abort(MPI_COMM_WORLD, 1);
      }
      if (!result_.empty())
        MPI_Allreduce(MPI_IN_PLACE, result_.data(), int(result_.size()), MPI_DOUBLE, MPI_SUM, MPI_COMM_WORLD);
    }
#endif
    arrived_ = 0;
    ++generation_;
    cv_.notify_all();
  }

  // With the lock held and no member left here: answer every collective with zeros until
  // the others finish (or none is left anywhere).
  void ServeAsZombie() {
#ifdef SELMLT_WITH_MPI
    if (!g_world.active || finished_) return;
    for (;;) {
      int hdr[3] = {0, 0, 0}, out[3];
      MPI_Allreduce(hdr, out, 3, MPI_INT, MPI_MAX, MPI_COMM_WORLD);
      if (out[1] || !out[2]) break;
      std::vector<double> zeros(size_t(out[0]), 0.0);
      if (!zeros.empty())
        MPI_Allreduce(MPI_IN_PLACE, zeros.data(), int(zeros.size()), MPI_DOUBLE, MPI_SUM, MPI_COMM_WORLD);
    }
    finished_ = true;
#endif
  }

  std::mutex m_;
  std::condition_variable cv_;
  int alive_;
  int arrived_ = 0;
  long generation_ = 0;
  bool finished_ = false;
  std::vector<double> acc_, result_;
};

std::shared_ptr<TeamHub> MakeTeamHub(int local_members) { return std::make_shared<TeamHub>(local_members); }

void FinishTeam(const std::shared_ptr<TeamHub>& hub) {
  if (hub) hub->Finish();
}

Team::Team(std::shared_ptr<TeamHub> hub, int local_index) : hub_(std::move(hub)), local_(local_index) {}

int Team::Index() const { return hub_ ? hub_->first_member + local_ : 0; }
int Team::Size() const { return hub_ ? hub_->members : 1; }
int Team::LeaderIndex() const { return hub_ ? hub_->leader.load() : 0; }
bool Team::Leader() const { return Index() == LeaderIndex(); }
int Team::Rank() const { return g_world.rank; }
int Team::Ranks() const { return g_world.ranks; }

void Team::SumAll(std::vector<double>& v) {
  if (!hub_) return;
  bytes_sent_ += v.size() * sizeof(double);
  hub_->SumAll(v);
}

std::vector<double> Team::Gather(const std::vector<double>& mine) {
  const size_t k = mine.size() + 1;  // a presence flag, then the values
  std::vector<double> all(size_t(Size()) * k, 0.0);
  double* slot = all.data() + size_t(Index()) * k;
  slot[0] = 1.0;
  std::copy(mine.begin(), mine.end(), slot + 1);
  SumAll(all);
  std::vector<double> out;
  out.reserve(size_t(Size()) * mine.size());
  int leader = -1;
  for (int i = 0; i < Size(); ++i) {
    if (leader < 0 && all[size_t(i) * k] > 0.5) leader = i;
    out.insert(out.end(), all.begin() + long(size_t(i) * k + 1), all.begin() + long(size_t(i + 1) * k));
  }
  if (hub_ && leader >= 0) hub_->leader = leader;
  return out;
}

void Team::Broadcast(std::vector<float>& values) {
  if (!Shared()) return;
  // The size first, then the values (the others contribute zeros).
  std::vector<double> n = {Leader() ? double(values.size()) : 0.0};
  SumAll(n);
  std::vector<double> d(size_t(n[0]), 0.0);
  if (Leader()) std::copy(values.begin(), values.end(), d.begin());
  SumAll(d);
  values.assign(d.begin(), d.end());
}

void Team::Leave() {
  if (hub_) hub_->Leave();
}

}  // namespace selmlt
