// The gateway's accept loop, connection streams (plain and TLS) and request routing; see
// gateway_connections.h.
#include "service/http/gateway_connections.h"

#include <arpa/inet.h>
#include <netdb.h>
#include <netinet/in.h>
#include <openssl/err.h>
#include <openssl/ssl.h>
#include <poll.h>
#include <sys/eventfd.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <mutex>
#include <optional>
#include <utility>
#include <vector>

#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/str_split.h"
#include "absl/strings/string_view.h"

namespace bailando::service {
namespace {

// A request head longer than this is handed to httplib as it is (which refuses it).
constexpr size_t kMaxHeadBytes = CPPHTTPLIB_HEADER_MAX_LENGTH + CPPHTTPLIB_REQUEST_URI_MAX_LENGTH;
constexpr size_t kReadChunkBytes = 16 << 10;

template <class Base>
class Processor final : public Base, public HttpRequestProcessor {
 public:
  using Base::Base;
  httplib::Server& server() override { return *this; }
  int listening_socket() const override { return this->svr_sock_; }
  bool ServeRequest(httplib::Stream& stream, bool close_connection,
                    bool& connection_closed) override {
    return this->process_request(stream, close_connection, connection_closed, nullptr);
  }
};

// Waits until `fd` is ready for `events` (or the stop eventfd fires). True when ready.
// A negative timeout waits for ever.
bool WaitFor(int fd, short events, int timeout_seconds, int stop_fd = -1) {
  pollfd fds[2] = {{fd, events, 0}, {stop_fd, POLLIN, 0}};
  const nfds_t count = stop_fd >= 0 ? 2 : 1;
  for (;;) {
    const int ready = ::poll(fds, count, timeout_seconds < 0 ? -1 : timeout_seconds * 1000);
    if (ready < 0 && errno == EINTR) continue;
    if (ready <= 0) return false;
    if (count == 2 && (fds[1].revents & POLLIN) != 0) return false;
    return fds[0].revents != 0;  // ready, or an error/hang-up the next read or write reports
  }
}

std::string AddressOf(const sockaddr_storage& address, socklen_t length, int* port) {
  char host[NI_MAXHOST] = "";
  char service[NI_MAXSERV] = "";
  if (getnameinfo(reinterpret_cast<const sockaddr*>(&address), length, host, sizeof host, service,
                  sizeof service, NI_NUMERICHOST | NI_NUMERICSERV) != 0) {
    *port = 0;
    return "";
  }
  *port = std::atoi(service);
  return host;
}

// One accepted connection as httplib sees it: a non-blocking socket (with TLS, an SSL session on
// it) read through a buffer, each read or write waiting at most its timeout for progress. A read
// and a write may run at once on two threads (the live socket); the SSL session is locked for
// each call, never while waiting.
class ConnectionStream final : public httplib::Stream {
 public:
  ConnectionStream(int fd, SSL* ssl, const ConnectionOptions& options)
      : fd_(fd),
        ssl_(ssl),
        read_timeout_(options.read_timeout_seconds),
        write_timeout_(options.write_timeout_seconds) {}

  bool is_readable() const override { return HasBuffered() || WaitFor(fd_, POLLIN, read_timeout_); }
  // Writable, and the client has not gone away (as httplib's own streams check: a stream's next
  // chunk is not generated for nobody).
  bool is_writable() const override { return WaitFor(fd_, POLLOUT, write_timeout_) && PeerAlive(); }

  // Whether bytes wait to be read without touching the socket (here or in the TLS session).
  bool HasBuffered() const {
    if (pos_ < buffer_.size()) return true;
    if (ssl_ == nullptr) return false;
    std::lock_guard<std::mutex> lock(ssl_mu_);
    return SSL_pending(ssl_) > 0;
  }

  ssize_t read(char* ptr, size_t size) override {
    if (pos_ == buffer_.size()) {
      if (size >= kReadChunkBytes) return Receive(ptr, size);
      if (!Fill()) return -1;
    }
    const size_t n = std::min(size, buffer_.size() - pos_);
    std::memcpy(ptr, buffer_.data() + pos_, n);
    pos_ += n;
    return static_cast<ssize_t>(n);
  }

  ssize_t write(const char* ptr, size_t size) override {
    for (;;) {
      ssize_t n;
      int error = 0;
      if (ssl_ != nullptr) {
        std::lock_guard<std::mutex> lock(ssl_mu_);
        n = SSL_write(ssl_, ptr, static_cast<int>(std::min<size_t>(size, 1 << 30)));
        if (n <= 0) error = SSL_get_error(ssl_, static_cast<int>(n));
      } else {
        n = ::send(fd_, ptr, size, MSG_NOSIGNAL);
        if (n < 0) error = errno;
      }
      if (n > 0) return n;
      if (!WaitAfter(error, POLLOUT)) return -1;
    }
  }

  void get_remote_ip_and_port(std::string& ip, int& port) const override {
    sockaddr_storage address{};
    socklen_t length = sizeof address;
    ip = getpeername(fd_, reinterpret_cast<sockaddr*>(&address), &length) == 0
             ? AddressOf(address, length, &port)
             : "";
  }
  void get_local_ip_and_port(std::string& ip, int& port) const override {
    sockaddr_storage address{};
    socklen_t length = sizeof address;
    ip = getsockname(fd_, reinterpret_cast<sockaddr*>(&address), &length) == 0
             ? AddressOf(address, length, &port)
             : "";
  }
  socket_t socket() const override { return fd_; }

  // Reads until the buffer holds a whole request head (or kMaxHeadBytes of one) and returns it
  // without consuming it; nullopt when the connection ended or stalled first.
  std::optional<std::string_view> PeekHead() {
    for (;;) {
      const std::string_view buffered(buffer_.data() + pos_, buffer_.size() - pos_);
      const size_t end = buffered.find("\r\n\r\n");
      if (end != std::string_view::npos) return buffered.substr(0, end + 4);
      if (buffered.size() >= kMaxHeadBytes) return buffered;
      if (!Fill(/*keep=*/true)) return std::nullopt;
    }
  }

 private:
  // Appends the next bytes to the buffer (dropping what was read unless `keep`).
  bool Fill(bool keep = false) {
    if (!keep || pos_ == buffer_.size()) {
      buffer_.erase(0, pos_);
      pos_ = 0;
    }
    const size_t old_size = buffer_.size();
    buffer_.resize(old_size + kReadChunkBytes);
    const ssize_t n = Receive(buffer_.data() + old_size, kReadChunkBytes);
    buffer_.resize(old_size + static_cast<size_t>(std::max<ssize_t>(n, 0)));
    return n > 0;
  }

  // One read from the socket (or the TLS session): > 0 bytes, 0 at the end, -1 on an error or a
  // stall.
  ssize_t Receive(char* ptr, size_t size) {
    for (;;) {
      ssize_t n;
      int error = 0;
      if (ssl_ != nullptr) {
        std::lock_guard<std::mutex> lock(ssl_mu_);
        n = SSL_read(ssl_, ptr, static_cast<int>(std::min<size_t>(size, 1 << 30)));
        if (n <= 0) error = SSL_get_error(ssl_, static_cast<int>(n));
        if (error == SSL_ERROR_ZERO_RETURN) return 0;
      } else {
        n = ::recv(fd_, ptr, size, 0);
        if (n == 0) return 0;
        if (n < 0) error = errno;
      }
      if (n > 0) return n;
      if (!WaitAfter(error, POLLIN)) return -1;
    }
  }

  // After a call that made no progress: true once the socket is ready for what it needs (TLS may
  // need to write to read, or the reverse; a plain socket, the caller's `direction`).
  bool WaitAfter(int error, short direction) const {
    if (ssl_ != nullptr) {
      if (error == SSL_ERROR_WANT_READ) return WaitFor(fd_, POLLIN, read_timeout_);
      if (error == SSL_ERROR_WANT_WRITE) return WaitFor(fd_, POLLOUT, write_timeout_);
      return false;
    }
    if (error == EINTR) return true;
    if (error != EAGAIN && error != EWOULDBLOCK) return false;
    return WaitFor(fd_, direction, direction == POLLIN ? read_timeout_ : write_timeout_);
  }

  // False once the client closed its side (a zero-byte read) or the socket failed.
  bool PeerAlive() const {
    pollfd fds = {fd_, POLLIN, 0};
    if (::poll(&fds, 1, 0) <= 0) return true;
    char byte;
    const ssize_t n = ::recv(fd_, &byte, 1, MSG_PEEK);
    return n > 0 || (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR));
  }

  const int fd_;
  SSL* const ssl_;
  const int read_timeout_;
  const int write_timeout_;
  mutable std::mutex ssl_mu_;
  std::string buffer_;
  size_t pos_ = 0;
};

// The head's method, path and whether it asks for a WebSocket.
RequestHead ParseHead(std::string_view text) {
  const absl::string_view head(text.data(), text.size());
  RequestHead parsed;
  const std::vector<absl::string_view> lines = absl::StrSplit(head, "\r\n");
  const std::vector<absl::string_view> words = absl::StrSplit(lines[0], ' ');
  if (words.size() != 3) return parsed;
  parsed.method = std::string(words[0]);
  parsed.path = std::string(words[1].substr(0, words[1].find('?')));
  for (size_t i = 1; i < lines.size(); ++i) {
    const size_t colon = lines[i].find(':');
    if (colon == absl::string_view::npos) continue;
    if (absl::EqualsIgnoreCase(absl::StripAsciiWhitespace(lines[i].substr(0, colon)), "upgrade") &&
        absl::StrContains(absl::AsciiStrToLower(lines[i].substr(colon + 1)), "websocket")) {
      parsed.websocket_upgrade = true;
    }
  }
  return parsed;
}

// The TLS handshake on a new connection (non-blocking, each step within the read timeout).
SSL* AcceptTls(SSL_CTX* context, int fd, int timeout_seconds) {
  SSL* ssl = SSL_new(context);
  if (ssl == nullptr) return nullptr;
  SSL_set_fd(ssl, fd);
  for (;;) {
    const int result = SSL_accept(ssl);
    if (result == 1) return ssl;
    const int error = SSL_get_error(ssl, result);
    const short events = error == SSL_ERROR_WANT_READ    ? POLLIN
                         : error == SSL_ERROR_WANT_WRITE ? POLLOUT
                                                         : 0;
    if (events == 0 || !WaitFor(fd, events, timeout_seconds)) break;
  }
  ERR_clear_error();
  SSL_free(ssl);
  return nullptr;
}

}  // namespace

std::unique_ptr<HttpRequestProcessor> MakeHttpRequestProcessor(const std::string& tls_cert_file,
                                                               const std::string& tls_key_file,
                                                               const std::string& tls_client_ca) {
  if (tls_cert_file.empty()) return std::make_unique<Processor<httplib::Server>>();
  return std::make_unique<Processor<httplib::SSLServer>>(
      tls_cert_file.c_str(), tls_key_file.c_str(),
      tls_client_ca.empty() ? nullptr : tls_client_ca.c_str());
}

absl::StatusOr<std::unique_ptr<GatewayConnections>> GatewayConnections::Start(
    HttpRequestProcessor* processor, bool tls, const ConnectionOptions& options,
    UpgradeRoute upgrade) {
  std::unique_ptr<GatewayConnections> connections(new GatewayConnections());
  connections->processor_ = processor;
  if (tls) {
    connections->ssl_context_ = static_cast<httplib::SSLServer&>(processor->server()).ssl_context();
  }
  connections->options_ = options;
  connections->upgrade_ = std::move(upgrade);
  connections->listen_fd_ = processor->listening_socket();
  connections->stop_fd_ = eventfd(0, EFD_CLOEXEC);
  if (connections->listen_fd_ < 0 || connections->stop_fd_ < 0) {
    return absl::InternalError("HTTP gateway: no listening socket");
  }
  connections->pool_ = std::make_unique<httplib::ThreadPool>(std::max(1, options.threads));
  connections->acceptor_ = std::thread([raw = connections.get()] { raw->AcceptLoop(); });
  return connections;
}

GatewayConnections::~GatewayConnections() {
  Stop();
  if (stop_fd_ >= 0) ::close(stop_fd_);
}

void GatewayConnections::Stop() {
  if (stopping_.exchange(true)) return;
  const uint64_t one = 1;
  if (::write(stop_fd_, &one, sizeof one) < 0) {
    // An eventfd write fails only on overflow, which one write cannot cause.
  }
  if (acceptor_.joinable()) acceptor_.join();
  if (listen_fd_ >= 0) ::close(listen_fd_);
  listen_fd_ = -1;
  if (pool_ != nullptr) pool_->shutdown();
}

void GatewayConnections::AcceptLoop() {
  while (WaitFor(listen_fd_, POLLIN, /*timeout_seconds=*/-1, stop_fd_)) {
    const int fd = ::accept4(listen_fd_, nullptr, nullptr, SOCK_NONBLOCK | SOCK_CLOEXEC);
    if (fd < 0) {
      // Out of descriptors: give the connections in flight a moment to close some.
      if (errno == EMFILE || errno == ENFILE) {
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
      }
      continue;
    }
    pool_->enqueue([this, fd] { Serve(fd); });
  }
}

void GatewayConnections::Serve(int fd) {
  SSL* ssl = nullptr;
  if (ssl_context_ != nullptr) {
    ssl = AcceptTls(static_cast<SSL_CTX*>(ssl_context_), fd, options_.read_timeout_seconds);
    if (ssl == nullptr) {
      ::close(fd);
      return;
    }
  }
  ConnectionStream stream(fd, ssl, options_);
  bool clean = true;
  for (int served = 0; served < options_.keep_alive_max_requests && !stopping_; ++served) {
    // The first request may take the read timeout to come; a kept-alive connection waits for
    // the next one less long; neither waits once the gateway stops.
    const int wait =
        served == 0 ? options_.read_timeout_seconds : options_.keep_alive_timeout_seconds;
    if (!stream.HasBuffered() && !WaitFor(fd, POLLIN, wait, stop_fd_)) break;
    std::optional<std::string_view> head = stream.PeekHead();
    if (!head.has_value()) break;
    const RequestHead parsed = ParseHead(*head);
    if (parsed.websocket_upgrade && parsed.method == "GET" && parsed.path == upgrade_.path) {
      upgrade_.serve(stream);
      clean = false;  // the socket closed the connection its own way
      break;
    }
    const bool last = served + 1 == options_.keep_alive_max_requests || stopping_;
    bool connection_closed = false;
    if (!processor_->ServeRequest(stream, last, connection_closed) || connection_closed) break;
  }
  if (ssl != nullptr) {
    if (clean) SSL_shutdown(ssl);
    SSL_free(ssl);
  }
  ::shutdown(fd, SHUT_RDWR);
  ::close(fd);
}

}  // namespace bailando::service
