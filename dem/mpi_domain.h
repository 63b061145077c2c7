#pragma once
// Domain decomposition over MPI ranks (dem/domain.h): one box per rank from recursive
// coordinate bisection by particle count, re-cut when the owned counts drift out of balance;
// particles migrate at neighbour-list builds, ghosts are exchanged with every rank whose box
// lies within the ghost width. mpi.h stays in the .cc.
#include <memory>
#include <vector>

#include "dem/domain.h"

namespace dem {

// Initialises MPI for the life of the object (MPI_Init_thread with MPI_THREAD_FUNNELED) when
// the process was started by an MPI launcher and MPI is not initialised yet, and finalises it
// at the end if it initialised it. Started on its own, the program stays serial.
class MpiSession {
 public:
  MpiSession(int& argc, char**& argv);
  ~MpiSession();
  MpiSession(const MpiSession&) = delete;
  MpiSession& operator=(const MpiSession&) = delete;
  int rank() const;
  int size() const;
  // Ends every rank of the job with exit status `code` (MPI_Abort); started on its own,
  // std::exit(code).
  [[noreturn]] void abort(int code) const;

 private:
  bool owner_ = false;
};

struct MpiDomainSettings {
  // Re-cut the boxes at a neighbour-list build when the largest owned count exceeds the
  // mean by this factor.
  double rebalance_threshold = 1.10;
};

class MpiDomain : public Domain {
 public:
  // Uses a duplicate of MPI_COMM_WORLD. MPI must be initialised.
  explicit MpiDomain(const MpiDomainSettings& s = {});
  ~MpiDomain() override;

  int rank() const override { return rank_; }
  int size() const override { return size_; }
  void sum(double* values, std::size_t n) override;
  double max(double v) override;
  void broadcast(double* values, std::size_t n, int root) override;
  std::uint64_t sum(std::uint64_t v) override;
  void partition(ParticleData& p, ParticlePayload* payload = nullptr) override;
  std::vector<double> gather(const std::vector<double>& mine) override;
  void migrate(ParticleData& p, ParticlePayload& payload) override;
  void build_ghosts(ParticleData& p, double width) override;
  bool update_ghosts_or_rebuild(ParticleData& p, bool rebuild_here) override;
  DomainBox box() const override { return boxes_[static_cast<std::size_t>(rank_)]; }
  std::vector<DomainBox> boxes() const override { return boxes_; }
  std::size_t n_recuts() const override { return recuts_; }
  double communication_seconds() const override { return comm_seconds_; }
  std::size_t n_collectives() const override { return collectives_; }

 private:
  int owner_of(const Vec3& x) const;
  void recut(const ParticleData& p);

  struct Impl;
  std::unique_ptr<Impl> impl_;
  MpiDomainSettings settings_;
  int rank_ = 0, size_ = 1;
  std::vector<DomainBox> boxes_;
  std::vector<std::vector<std::uint32_t>> ghost_send_;  // owned indices sent to each rank
  std::vector<int> ghost_recv_count_;                   // ghosts received from each rank
  std::size_t recuts_ = 0;
  double comm_seconds_ = 0.0;
  std::size_t collectives_ = 0;
  friend class CommTimer;
};

// An MpiDomain when this program runs on more than one rank, else the serial Domain.
std::shared_ptr<Domain> make_domain(const MpiDomainSettings& s = {});

}  // namespace dem
