// The members of one render job and the collectives they share.
//
// A member is one OpenCL device rendering its own film; a process runs one member per
// device in threads, and under MPI every rank is such a process. All members run the
// same driver code, so they reach the same collectives in the same order; a collective
// completes when every member still in the job has arrived:
//   - within a process, the members meet in a TeamHub (mutex and condition variable);
//     the last to arrive completes the collective for all of them;
//   - across processes, that member then runs the MPI part for its process (so MPI is
//     called by one thread at a time: MPI_THREAD_SERIALIZED).
//
// A member that fails leaves (Leave()): later collectives go on without it. A process
// whose members have all left keeps answering the other ranks' collectives with zeros
// until the job ends (the MPI part sends a header first, so such a process learns each
// collective's size without running the driver), and the others keep their work.
#pragma once

#include <memory>
#include <string>
#include <vector>

namespace selmlt {

class TeamHub;

// One member's handle on its job. Copyable; a default-constructed Team is a job of one
// member, for which every collective is the identity.
class Team {
 public:
  Team() = default;
  Team(std::shared_ptr<TeamHub> hub, int local_index);

  int Index() const;  // this member's index in the whole job (rank by rank, device by device)
  int Size() const;   // members in the whole job (those that have left included)
  bool Shared() const { return Size() > 1; }
  // The lowest-indexed member still in the job at the last Gather(): the one that prints
  // the progress line, builds what is built once, and writes the outputs.
  bool Leader() const;
  int LeaderIndex() const;
  int Rank() const;   // MPI rank of this member's process (0 without MPI)
  int Ranks() const;

  // Element-wise sum over every member still in the job; every member gets the sum.
  void SumAll(std::vector<double>& values);
  // Every member's `mine` (all of the same length k), in member order: Size() x k values.
  // A member that has left reads as zeros. Also records who is still in the job.
  std::vector<double> Gather(const std::vector<double>& mine);
  // The leader's `values` to every member (the others' sizes are replaced).
  void Broadcast(std::vector<float>& values);
  // This member failed: it takes no part in later collectives.
  void Leave();
  // Bytes this member has sent into collectives so far (each SumAll sends its values).
  size_t BytesSent() const { return bytes_sent_; }

 private:
  std::shared_ptr<TeamHub> hub_;
  int local_ = 0;
  size_t bytes_sent_ = 0;
};

// The processes of an MPI job, when selmlt was built with MPI and started by mpirun.
struct MpiWorld {
  int rank = 0, ranks = 1;
  bool active = false;
  std::string host;  // this rank's host name
};

// Starts MPI when the process was launched by an MPI launcher (Open MPI's or a PMI
// environment) and selmlt was built with it; otherwise a world of one. Call once, first.
const MpiWorld& InitMpi(int* argc, char*** argv);
const MpiWorld& World();
void FinalizeMpi();
// Ends every rank of the job with `code` (MPI_Abort); returns when MPI is not active.
void AbortMpi(int code);
bool BuiltWithMpi();

// The hub of this process's `local_members` members, joined to the MPI world when it is
// active. Construct it in every process of the job at the same point (it counts the
// members of every rank).
std::shared_ptr<TeamHub> MakeTeamHub(int local_members);
// Called once per process when its members are done: under MPI, waits for the others'
// last collective (a process whose members all left has been answering until then).
void FinishTeam(const std::shared_ptr<TeamHub>& hub);

}  // namespace selmlt
