#include "dem/mpi_domain.h"

#include <mpi.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <stdexcept>
#include <string>

#include "dem/particles.h"

namespace dem {

namespace {

void check(int rc, const char* what) {
  if (rc != MPI_SUCCESS) throw std::runtime_error(std::string("MPI call failed: ") + what);
}

// Exchanges variable-length blocks of doubles: send[r] goes to rank r; returns the blocks
// received, concatenated in rank order, with counts[r] values from rank r.
std::vector<double> all_to_all(MPI_Comm comm, const std::vector<std::vector<double>>& send,
                               std::vector<int>& counts) {
  const int n = static_cast<int>(send.size());
  std::vector<int> scount(n), sdispl(n, 0), rdispl(n, 0);
  counts.assign(n, 0);
  for (int r = 0; r < n; ++r) scount[r] = static_cast<int>(send[r].size());
  check(MPI_Alltoall(scount.data(), 1, MPI_INT, counts.data(), 1, MPI_INT, comm), "Alltoall");
  std::vector<double> sbuf;
  for (int r = 0; r < n; ++r) {
    sdispl[r] = static_cast<int>(sbuf.size());
    sbuf.insert(sbuf.end(), send[r].begin(), send[r].end());
  }
  int total = 0;
  for (int r = 0; r < n; ++r) {
    rdispl[r] = total;
    total += counts[r];
  }
  std::vector<double> rbuf(static_cast<std::size_t>(total));
  check(MPI_Alltoallv(sbuf.data(), scount.data(), sdispl.data(), MPI_DOUBLE, rbuf.data(),
                      counts.data(), rdispl.data(), MPI_DOUBLE, comm),
        "Alltoallv");
  return rbuf;
}

constexpr std::size_t kGhostUpdateValues = 9;  // x, y, z, v, omega

}  // namespace

// Adds the wall-clock time of its scope to the domain's communication time.
class CommTimer {
 public:
  explicit CommTimer(MpiDomain& d) : d_(d), t0_(std::chrono::steady_clock::now()) {}
  ~CommTimer() {
    d_.comm_seconds_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0_).count();
    ++d_.collectives_;
  }

 private:
  MpiDomain& d_;
  std::chrono::steady_clock::time_point t0_;
};

struct MpiDomain::Impl {
  MPI_Comm comm = MPI_COMM_NULL;
  // update_ghosts_or_rebuild buffers (counts and displacements fixed between builds).
  std::vector<int> scount, sdispl, rcount, rdispl;
  std::vector<double> sbuf, rbuf;
};

namespace {
// True when a launcher (mpirun, mpiexec, srun) started this process: a program run on its
// own stays serial and does not load the MPI runtime's buffers.
bool launched_by_mpi() {
  for (const char* v : {"OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "PMIX_RANK", "MPI_LOCALNRANKS"})
    if (std::getenv(v)) return true;
  return false;
}
}  // namespace

MpiSession::MpiSession(int& argc, char**& argv) {
  int done = 0;
  check(MPI_Initialized(&done), "Initialized");
  if (!done && launched_by_mpi()) {
    int provided = 0;
    check(MPI_Init_thread(&argc, &argv, MPI_THREAD_FUNNELED, &provided), "Init_thread");
    owner_ = true;
  }
}

MpiSession::~MpiSession() {
  if (owner_) {
    int finished = 0;
    MPI_Finalized(&finished);
    if (!finished) MPI_Finalize();
  }
}

int MpiSession::rank() const {
  int done = 0, r = 0;
  MPI_Initialized(&done);
  if (done) MPI_Comm_rank(MPI_COMM_WORLD, &r);
  return r;
}

void MpiSession::abort(int code) const {
  int done = 0, finished = 0;
  MPI_Initialized(&done);
  MPI_Finalized(&finished);
  if (done && !finished) MPI_Abort(MPI_COMM_WORLD, code);
  std::exit(code);
}

int MpiSession::size() const {
  int done = 0, s = 1;
  MPI_Initialized(&done);
  if (done) MPI_Comm_size(MPI_COMM_WORLD, &s);
  return s;
}

MpiDomain::MpiDomain(const MpiDomainSettings& s) : impl_(std::make_unique<Impl>()), settings_(s) {
  int done = 0;
  MPI_Initialized(&done);
  if (!done) throw std::logic_error("MpiDomain: MPI is not initialised (use dem::MpiSession)");
  check(MPI_Comm_dup(MPI_COMM_WORLD, &impl_->comm), "Comm_dup");
  MPI_Comm_rank(impl_->comm, &rank_);
  MPI_Comm_size(impl_->comm, &size_);
  boxes_.assign(static_cast<std::size_t>(size_), DomainBox{});
  ghost_send_.resize(static_cast<std::size_t>(size_));
  ghost_recv_count_.assign(static_cast<std::size_t>(size_), 0);
  if (!(settings_.rebalance_threshold >= 1.0))
    throw std::invalid_argument("MpiDomain: rebalance threshold must be at least 1");
}

MpiDomain::~MpiDomain() {
  int finished = 0;
  MPI_Finalized(&finished);
  if (!finished && impl_->comm != MPI_COMM_NULL) MPI_Comm_free(&impl_->comm);
}

void MpiDomain::broadcast(double* values, std::size_t n, int root) {
  if (n == 0) return;
  CommTimer timer(*this);
  check(MPI_Bcast(values, static_cast<int>(n), MPI_DOUBLE, root, impl_->comm), "Bcast");
}

void MpiDomain::sum(double* values, std::size_t n) {
  if (n == 0) return;
  // Gathered and summed in rank order: the same bits on every rank, for any MPI library.
  std::vector<double> all(n * static_cast<std::size_t>(size_));
  CommTimer timer(*this);
  check(MPI_Allgather(values, static_cast<int>(n), MPI_DOUBLE, all.data(), static_cast<int>(n),
                      MPI_DOUBLE, impl_->comm),
        "Allgather");
  for (std::size_t k = 0; k < n; ++k) {
    double s = all[k];
    for (int r = 1; r < size_; ++r) s += all[static_cast<std::size_t>(r) * n + k];
    values[k] = s;
  }
}

double MpiDomain::max(double v) {
  CommTimer timer(*this);
  double out = v;
  check(MPI_Allreduce(&v, &out, 1, MPI_DOUBLE, MPI_MAX, impl_->comm), "Allreduce");
  return out;
}

std::uint64_t MpiDomain::sum(std::uint64_t v) {
  CommTimer timer(*this);
  std::uint64_t out = v;
  check(MPI_Allreduce(&v, &out, 1, MPI_UINT64_T, MPI_SUM, impl_->comm), "Allreduce");
  return out;
}

int MpiDomain::owner_of(const Vec3& x) const {
  if (boxes_[static_cast<std::size_t>(rank_)].contains(x)) return rank_;
  for (int r = 0; r < size_; ++r)
    if (boxes_[static_cast<std::size_t>(r)].contains(x)) return r;
  return rank_;  // not finite: stays (the state check names it)
}

void MpiDomain::partition(ParticleData& p, ParticlePayload* payload) {
  std::vector<Vec3> pts(p.n_owned());
  for (std::size_t i = 0; i < p.n_owned(); ++i) pts[i] = p.position(i);
  boxes_ = recursive_bisection(pts, size_);
  std::vector<std::uint8_t> keep(p.n_owned());
  for (std::size_t i = 0; i < p.n_owned(); ++i) keep[i] = owner_of(pts[i]) == rank_;
  if (payload) {
    ParticlePayload kept;
    for (std::size_t i = 0; i < p.n_owned(); ++i) {
      if (!keep[i]) continue;
      kept.data.insert(kept.data.end(), payload->begin(i), payload->begin(i) + payload->length(i));
      kept.close_particle();
    }
    *payload = std::move(kept);
  }
  p.keep_owned(keep);
  // This rank's share, with room for the ghosts (a quarter of it), not the whole specimen's.
  p.fit_capacity(p.n_owned() + p.n_owned() / 4);
}

std::vector<double> MpiDomain::gather(const std::vector<double>& mine) {
  CommTimer timer(*this);
  const int n = static_cast<int>(mine.size());
  std::vector<int> counts(static_cast<std::size_t>(size_)), displ(static_cast<std::size_t>(size_), 0);
  check(MPI_Gather(&n, 1, MPI_INT, counts.data(), 1, MPI_INT, 0, impl_->comm), "Gather");
  int total = 0;
  for (int r = 0; r < size_; ++r) {
    displ[static_cast<std::size_t>(r)] = total;
    total += counts[static_cast<std::size_t>(r)];
  }
  std::vector<double> all(rank_ == 0 ? static_cast<std::size_t>(total) : 0);
  check(MPI_Gatherv(mine.data(), n, MPI_DOUBLE, all.data(), counts.data(), displ.data(),
                    MPI_DOUBLE, 0, impl_->comm),
        "Gatherv");
  return all;
}

void MpiDomain::recut(const ParticleData& p) {
  const int n = static_cast<int>(3 * p.n_owned());
  std::vector<int> counts(static_cast<std::size_t>(size_)), displ(static_cast<std::size_t>(size_), 0);
  check(MPI_Allgather(&n, 1, MPI_INT, counts.data(), 1, MPI_INT, impl_->comm), "Allgather");
  int total = 0;
  for (int r = 0; r < size_; ++r) {
    displ[static_cast<std::size_t>(r)] = total;
    total += counts[static_cast<std::size_t>(r)];
  }
  std::vector<double> mine(static_cast<std::size_t>(n)), all(static_cast<std::size_t>(total));
  for (std::size_t i = 0; i < p.n_owned(); ++i) {
    mine[3 * i] = p.x[i]; mine[3 * i + 1] = p.y[i]; mine[3 * i + 2] = p.z[i];
  }
  check(MPI_Allgatherv(mine.data(), n, MPI_DOUBLE, all.data(), counts.data(), displ.data(),
                       MPI_DOUBLE, impl_->comm),
        "Allgatherv");
  std::vector<Vec3> pts(static_cast<std::size_t>(total / 3));
  for (std::size_t k = 0; k < pts.size(); ++k) pts[k] = {all[3 * k], all[3 * k + 1], all[3 * k + 2]};
  boxes_ = recursive_bisection(pts, size_);
  ++recuts_;
}

void MpiDomain::migrate(ParticleData& p, ParticlePayload& payload) {
  p.drop_ghosts();
  // Load balance: re-cut when the largest owned count exceeds the mean by the threshold.
  const std::uint64_t mine = p.n_owned();
  std::uint64_t largest = 0;
  {
    CommTimer timer(*this);
    check(MPI_Allreduce(&mine, &largest, 1, MPI_UINT64_T, MPI_MAX, impl_->comm), "Allreduce");
  }
  const double mean = static_cast<double>(sum(mine)) / size_;
  if (mean > 0.0 && static_cast<double>(largest) > settings_.rebalance_threshold * mean) recut(p);

  const std::size_t n = p.n_owned();
  std::vector<std::vector<double>> send(static_cast<std::size_t>(size_));
  std::vector<std::uint8_t> keep(n, 1);
  double state[ParticleData::kPackedValues];
  for (std::size_t i = 0; i < n; ++i) {
    const int r = owner_of(p.position(i));
    if (r == rank_) continue;
    keep[i] = 0;
    auto& b = send[static_cast<std::size_t>(r)];
    p.pack(i, state);
    b.insert(b.end(), state, state + ParticleData::kPackedValues);
    b.push_back(static_cast<double>(payload.length(i)));
    b.insert(b.end(), payload.begin(i), payload.begin(i) + payload.length(i));
  }
  std::vector<int> counts;
  std::vector<double> recv;
  {
    CommTimer timer(*this);
    recv = all_to_all(impl_->comm, send, counts);
  }
  // Kept particles and their payload, in order (moved forward within the payload's own
  // buffer: a record only moves towards the front); then the received ones.
  p.keep_owned(keep);
  std::size_t end = 0, kept = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (!keep[i]) continue;
    // offset[kept + 1] is overwritten only when every record before i was kept, i.e. with
    // its own value, so offset[i] and offset[i + 1] are still the old ones here.
    const std::size_t from = payload.offset[i], len = payload.length(i);
    if (end != from)
      std::copy(payload.data.begin() + static_cast<std::ptrdiff_t>(from),
                payload.data.begin() + static_cast<std::ptrdiff_t>(from + len),
                payload.data.begin() + static_cast<std::ptrdiff_t>(end));
    end += len;
    payload.offset[++kept] = end;
  }
  payload.data.resize(end);
  payload.offset.resize(kept + 1);
  std::size_t at = 0;
  while (at < recv.size()) {
    p.append_packed(&recv[at], false);
    at += ParticleData::kPackedValues;
    const auto len = static_cast<std::size_t>(recv[at++]);
    payload.data.insert(payload.data.end(), recv.begin() + static_cast<std::ptrdiff_t>(at),
                        recv.begin() + static_cast<std::ptrdiff_t>(at + len));
    payload.close_particle();
    at += len;
  }
}

void MpiDomain::build_ghosts(ParticleData& p, double width) {
  p.drop_ghosts();
  const double w2 = width * width;
  const std::size_t n = p.n_owned();
  std::vector<std::vector<double>> send(static_cast<std::size_t>(size_));
  for (auto& s : ghost_send_) s.clear();
  double state[ParticleData::kPackedValues];
  for (std::size_t i = 0; i < n; ++i) {
    const Vec3 x = p.position(i);
    for (int r = 0; r < size_; ++r) {
      if (r == rank_ || !(boxes_[static_cast<std::size_t>(r)].distance2(x) < w2)) continue;
      ghost_send_[static_cast<std::size_t>(r)].push_back(static_cast<std::uint32_t>(i));
      p.pack(i, state);
      send[static_cast<std::size_t>(r)].insert(send[static_cast<std::size_t>(r)].end(), state,
                                               state + ParticleData::kPackedValues);
    }
  }
  std::vector<int> counts;
  std::vector<double> recv;
  {
    CommTimer timer(*this);
    recv = all_to_all(impl_->comm, send, counts);
  }
  for (std::size_t at = 0; at < recv.size(); at += ParticleData::kPackedValues)
    p.append_packed(&recv[at], true);
  // Fixed counts and displacements for update_ghosts_or_rebuild: each rank's ghost values
  // and one value more, the rebuild flag.
  Impl& m = *impl_;
  m.scount.assign(static_cast<std::size_t>(size_), 0);
  m.sdispl.assign(static_cast<std::size_t>(size_), 0);
  m.rcount.assign(static_cast<std::size_t>(size_), 0);
  m.rdispl.assign(static_cast<std::size_t>(size_), 0);
  int s = 0, t = 0;
  for (int r = 0; r < size_; ++r) {
    const auto ru = static_cast<std::size_t>(r);
    ghost_recv_count_[ru] = counts[ru] / static_cast<int>(ParticleData::kPackedValues);
    m.scount[ru] = static_cast<int>(ghost_send_[ru].size() * kGhostUpdateValues) + 1;
    m.rcount[ru] = ghost_recv_count_[ru] * static_cast<int>(kGhostUpdateValues) + 1;
    m.sdispl[ru] = s;
    m.rdispl[ru] = t;
    s += m.scount[ru];
    t += m.rcount[ru];
  }
  m.sbuf.resize(static_cast<std::size_t>(s));
  m.rbuf.resize(static_cast<std::size_t>(t));
}

// The ghost update, with the rebuild flag as one more value to every rank; the largest flag
// received (own included) is the decision.
bool MpiDomain::update_ghosts_or_rebuild(ParticleData& p, bool rebuild_here) {
  Impl& m = *impl_;
  const double flag = rebuild_here ? 1.0 : 0.0;
  std::size_t k = 0;
  for (int r = 0; r < size_; ++r) {
    for (std::uint32_t i : ghost_send_[static_cast<std::size_t>(r)]) {
      double* b = &m.sbuf[k];
      b[0] = p.x[i]; b[1] = p.y[i]; b[2] = p.z[i];
      b[3] = p.vx[i]; b[4] = p.vy[i]; b[5] = p.vz[i];
      b[6] = p.wx[i]; b[7] = p.wy[i]; b[8] = p.wz[i];
      k += kGhostUpdateValues;
    }
    m.sbuf[k++] = flag;
  }
  {
    CommTimer timer(*this);
    check(MPI_Alltoallv(m.sbuf.data(), m.scount.data(), m.sdispl.data(), MPI_DOUBLE, m.rbuf.data(),
                        m.rcount.data(), m.rdispl.data(), MPI_DOUBLE, impl_->comm),
          "Alltoallv");
  }
  double decision = flag;
  std::size_t g = p.n_owned(), at = 0;
  for (int r = 0; r < size_; ++r) {
    for (int c = 0; c < ghost_recv_count_[static_cast<std::size_t>(r)]; ++c, ++g, at += kGhostUpdateValues) {
      const double* b = &m.rbuf[at];
      p.x[g] = b[0]; p.y[g] = b[1]; p.z[g] = b[2];
      p.vx[g] = b[3]; p.vy[g] = b[4]; p.vz[g] = b[5];
      p.wx[g] = b[6]; p.wy[g] = b[7]; p.wz[g] = b[8];
    }
    decision = std::max(decision, m.rbuf[at++]);
  }
  return decision > 0.0;
}

std::shared_ptr<Domain> make_domain(const MpiDomainSettings& s) {
  int done = 0;
  MPI_Initialized(&done);
  if (done) {
    int size = 1;
    MPI_Comm_size(MPI_COMM_WORLD, &size);
    if (size > 1) return std::make_shared<MpiDomain>(s);
  }
  return std::make_shared<Domain>();
}

}  // namespace dem
