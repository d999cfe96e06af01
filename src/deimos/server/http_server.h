#pragma once
/// @file
/// `deimos serve`: rooms served over HTTP and WebSocket (Boost.Beast). A room is one robot in
/// one world: one operator drives it, any number of spectators watch; it runs its session's
/// fixed-step tick (operator input -> embody -> sim -> record -> state to every client), locked
/// to the operator's inputs (tick_pacer.h), on worker threads shared by every room
/// (tick_pool.h). The server is made with one room (the main one, what the single-room URLs
/// reach); more are made from a catalog (session/catalog.h) through the lobby and the API, and
/// closed when left empty. The network runs on one thread, the store and the making of rooms
/// on workers. Static files come from the built web client, the robot's, world's and objects'
/// glb from the `rig` module (made once per robot and world, kept in memory).

#include <atomic>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "deimos/common/result.h"
#include "deimos/session/catalog.h"
#include "deimos/session/session.h"
#include "deimos/session/task_card.h"
#include "deimos/session/tick.h"

namespace deimos::server {

/// When a room's ticks run (docs/protocol.md, "Input as it arrives").
enum class TickPhase {
  kInput,  ///< locked to the operator's inputs: a tick starts as its input arrives
  kFixed,  ///< a fixed grid: each tick takes the newest input at its start (up to a period late)
};

struct ServerOptions {
  std::string bind = "127.0.0.1";
  unsigned short port = 8080;  ///< 0: any free port (see Server::port())
  std::filesystem::path web_root;  ///< the built client (index.html, app.js); may be empty
  std::string token;  ///< when set, /ws and /api need ?token=... (the operator's: it may drive)
  /// With `token`: a second token that lets a client watch (spectators, GET /api, notes) but
  /// not drive or switch recording.
  std::string spectator_token;
  int max_spectators = 64;  ///< more are refused with an error message that says so
  /// TLS (HTTPS and WSS): a PEM certificate chain and private key, or a self-signed
  /// certificate made at start-up. Binding beyond loopback needs TLS and a token.
  std::filesystem::path tls_cert, tls_key;
  bool tls_self_signed = false;
  /// Where episodes go: a SQLite file or a `postgresql://` URL (empty: never record). While
  /// recording is on, an episode starts when an operator starts driving and ends when they
  /// leave, when the world is reset, or when recording is switched off (from the client's
  /// `recording` message or POST /api/recording).
  std::string record_db;
  bool record = true;        ///< recording is on at start
  std::string task;          ///< the task label of the episodes (changeable from the client)
  std::filesystem::path spill_dir = ".";  ///< where an episode goes on if the database is away too long
  std::string software = "deimos";  ///< written into each episode
  /// The robot alone (`deimos serve --autonomous`): while no operator drives, the robot
  /// commands itself through what this makes (an act::Executor), from the world's start;
  /// when it is done the world is reset after `autonomous_pause` s and it starts again. Each
  /// run is an episode (task label `<task>-robot`), its decisions as annotations.
  std::function<Result<std::unique_ptr<session::Commander>>(const session::Session&)> autonomous;
  double autonomous_pause = 3.0;
  /// What the operator is asked to do (judged by the simulation, shown as ghosts and on the
  /// heads-up display); empty name: the world's whole task.
  session::TaskCard task_card;
  TickPhase tick_phase = TickPhase::kInput;
  /// What more rooms are made of (the lobby's choices); null: the main room only.
  std::shared_ptr<const session::Catalog> catalog;
  int max_rooms = 8;             ///< rooms at most, the main one included; more are refused, saying so
  double room_idle_close = 300;  ///< a made room nobody has been in for this long (s) is closed
  int tick_threads = 0;          ///< the worker threads the rooms tick on; 0: one per core
  /// Each operator's turn begins in a fresh world (the rooms made from the lobby: a task for
  /// each person); false: the world stays as the last one left it (the main room).
  bool fresh_world_per_operator = false;
  /// kInput: how long a tick waits for its input past its nominal time before the world goes
  /// on without it, in periods.
  double input_grace = 1.5;
};

/// A self-signed certificate (EC P-256, SHA-256, valid for a year) for `hosts` (IP addresses or
/// names, as subject alternative names): PEM certificate, PEM key and its SHA-256 fingerprint.
struct SelfSignedCertificate {
  std::string cert_pem, key_pem, fingerprint;
};
Result<SelfSignedCertificate> MakeSelfSignedCertificate(const std::vector<std::string>& hosts);

/// Counters of a running room (read from any thread). Server::stats() is the main room's.
struct ServerStats {
  std::atomic<std::uint64_t> ticks{0};
  std::atomic<std::uint64_t> inputs{0};     ///< operator inputs accepted
  std::atomic<std::uint64_t> rejected{0};   ///< client messages refused (malformed, wrong role, ...)
  std::atomic<int> operators{0}, spectators{0};
  std::atomic<std::uint64_t> bytes_sent{0};
  std::atomic<double> last_tick_ms{0};
  std::atomic<std::int64_t> recording{0};  ///< the episode being recorded, 0 when none
  std::atomic<bool> record{false};          ///< recording is switched on
  std::atomic<int> episodes_recorded{0};
  std::atomic<std::uint64_t> input_ticks{0};  ///< ticks started by their input's arrival (TickPhase::kInput)
  std::atomic<std::uint64_t> late_ticks{0};   ///< ticks that went on without their input (it was late)
  std::atomic<std::uint64_t> missed_ticks{0};  ///< ticks not done before the next was due (a busy machine)
};

class Server {
 public:
  /// Makes the assets (glb of robot, furniture and objects; the exporter's warnings go to
  /// `diagnostics`) and binds. Errors: a bind address beyond loopback without a token and TLS, a
  /// port in use, an export that fails.
  static Result<std::unique_ptr<Server>> Create(std::unique_ptr<session::Session> session, ServerOptions options,
                                                Diagnostics& diagnostics);
  ~Server();
  Server(const Server&) = delete;
  Server& operator=(const Server&) = delete;

  /// Starts the network and tick threads; returns at once.
  void Start();
  /// Stops both threads and closes every connection. Idempotent.
  void Stop();
  /// Blocks until Stop() (from another thread or a signal handler via RequestStop()).
  void Wait();
  /// Asks the server to stop (async-signal-safe).
  void RequestStop() { stop_requested_ = true; }

  unsigned short port() const;
  /// The main room's counters (the network's bytes for every HTTP reply included).
  const ServerStats& stats() const;
  /// True when serving HTTPS/WSS; the certificate's SHA-256 fingerprint (to check in the
  /// headset's browser) when it is self-signed.
  bool tls() const;
  const std::string& tls_fingerprint() const;
  /// The durations of the main room's ticks so far (ms: mapping, world, state message), at most
  /// the last 100,000. Allocates.
  std::vector<double> TickTimes() const;
  /// The rooms open now (ids), the main one first.
  std::vector<std::string> Rooms() const;

  struct Impl;

 private:
  Server() = default;
  std::unique_ptr<Impl> impl_;
  std::atomic<bool> stop_requested_{false};
};

/// True for 127.0.0.0/8, ::1 and "localhost".
bool IsLoopback(const std::string& address);

}  // namespace deimos::server
