// /livez, /readyz and /healthz (see health_probes.h).
#include "service/http/health_probes.h"

#include <httplib.h>

#include "absl/strings/str_cat.h"

namespace bailando::service {

void RegisterHealthProbes(const HealthProbes& probes, httplib::Server& http) {
  http.Get("/livez", [probes](const httplib::Request&, httplib::Response& response) {
    if (probes.check_alive) probes.check_alive();
    response.set_header("Cache-Control", "no-store");
    response.set_content("ok\n", "text/plain; charset=utf-8");
  });
  const auto readiness = [probes](const httplib::Request&, httplib::Response& response) {
    const std::string reason = probes.not_ready_reason ? probes.not_ready_reason() : "";
    response.set_header("Cache-Control", "no-store");
    if (reason.empty()) {
      response.set_content("ok\n", "text/plain; charset=utf-8");
      return;
    }
    response.status = 503;
    response.set_header("Retry-After", kRetryAfterSeconds);
    response.set_content(absl::StrCat("not ready: ", reason, "\n"), "text/plain; charset=utf-8");
  };
  http.Get("/readyz", readiness);
  http.Get("/healthz", readiness);
}

}  // namespace bailando::service
