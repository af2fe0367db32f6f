// The HTTP probes of the metrics port and of the HTTP/JSON gateway (no token on either):
//   GET /livez    200 "ok" whenever the server's threads answer (the probe takes the server's
//                 locks): it does not depend on the model, so a pod that loads or drains is not
//                 restarted; a wedged server does not answer, and the probe's timeout fails it.
//   GET /readyz   200 "ok" when a stream can start (a model is loaded and the server is not
//                 draining), else 503 "not ready: <why>" with Retry-After.
//   GET /healthz  the same as /readyz (the only probe of 0.1; kept for existing setups).
#pragma once

#include <functional>
#include <string>

namespace httplib {
class Server;
}

namespace bailando::service {

// Seconds a 503 tells the client to wait (Retry-After): loading and draining last seconds.
inline constexpr char kRetryAfterSeconds[] = "1";

struct HealthProbes {
  // Why no stream can start now; empty = ready. Unset = always ready.
  std::function<std::string()> not_ready_reason;
  // Returns once the server's shared state answers (it takes the locks the RPCs take). Unset =
  // nothing to check.
  std::function<void()> check_alive;
};

// Serves /livez, /readyz and /healthz on `http` (before it listens).
void RegisterHealthProbes(const HealthProbes& probes, httplib::Server& http);

}  // namespace bailando::service
