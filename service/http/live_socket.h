// GET /v1/live: a WebSocket that carries one live Generate call (docs/service.md, "The live
// socket"), served on the HTTP gateway's connections (service/http/gateway_connections.h).
//
// Up: the first message is GenerateOptions as JSON text (with `pcm`; `input` may be left out:
// INPUT_KIND_PCM), then binary messages of raw PCM, each a whole number of samples; an empty
// binary message ends the music (the call's half-close). Down: one text message per
// GenerateResponse, in the NDJSON route's JSON mapping (service/http/gateway_json.h), and at the
// end a close: 1000 after the summary; after an error its {"error": {...}} message, then 4000 + the
// error's HTTP status (4400, 4401, 4429, 4503, 4504, ...), or for a message the socket itself
// refuses 1003 (the wrong kind: binary before the options, text after them), 1007 (options that
// are not JSON, PCM that is not whole samples) or 1009 (over the size limit).
// Below the socket is a DanceService Generate call on the in-process channel, as for every other
// route: the service authenticates, admits, limits and meters it. The call starts with the socket
// (so a missing or wrong token is refused before any audio is sent) and is cancelled when the
// socket closes or breaks (its slot is free at once).
// Credentials: a browser cannot set headers on a WebSocket, so the token comes as the offered
// subprotocol `bailando.bearer.<the token in base64url, unpadded>` beside `bailando.v1` (the one
// selected; the token is never echoed); other clients may send `Authorization: Bearer <token>`.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include <grpcpp/grpcpp.h>
#include <httplib.h>

namespace bailando::service {

struct LiveSocketOptions {
  // The largest message up (options or PCM); a bigger one is refused with 1009. Messages are
  // buffered whole, so this bounds a socket's memory.
  int64_t max_message_bytes = 1 << 20;
  // Besides the page's own origin, the one other Origin a browser may open the socket from
  // (--http_cors_origin); empty = the same origin only. Clients without an Origin header pass.
  std::string cors_origin;
  bool tls = false;  // the origin's scheme is https
};

class LiveSockets {
 public:
  LiveSockets(const LiveSocketOptions& options, std::shared_ptr<grpc::Channel> channel);
  ~LiveSockets();
  LiveSockets(const LiveSockets&) = delete;
  LiveSockets& operator=(const LiveSockets&) = delete;

  // Serves one socket whose upgrade request is the next thing on `stream`; returns once it is
  // closed and its call has ended.
  void Serve(httplib::Stream& stream);

 private:
  struct Shared;
  std::unique_ptr<Shared> shared_;
};

// The subprotocol that carries `token` (tests and clients build it with this).
std::string BearerSubprotocol(const std::string& token);

}  // namespace bailando::service
