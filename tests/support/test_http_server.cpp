#include "tests/support/test_http_server.h"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cctype>
#include <chrono>
#include <cstdlib>
#include <stdexcept>

#include <rapidjson/stringbuffer.h>
#include <rapidjson/writer.h>

#include "core/text.h"

namespace curricullm::testing {

namespace {

std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

void send_all(int fd, const std::string& data) {
  size_t sent = 0;
  while (sent < data.size()) {
    ssize_t n = ::send(fd, data.data() + sent, data.size() - sent, MSG_NOSIGNAL);
    if (n <= 0) return;  // the client went away
    sent += static_cast<size_t>(n);
  }
}

const char* reason_phrase(int status) {
  switch (status) {
    case 200:
      return "OK";
    case 400:
      return "Bad Request";
    case 401:
      return "Unauthorized";
    case 403:
      return "Forbidden";
    case 404:
      return "Not Found";
    case 408:
      return "Request Timeout";
    case 409:
      return "Conflict";
    case 429:
      return "Too Many Requests";
    case 500:
      return "Internal Server Error";
    case 502:
      return "Bad Gateway";
    case 503:
      return "Service Unavailable";
    default:
      return "Status";
  }
}

}  // namespace

HttpReply chat_completion_reply(const std::vector<std::string>& choices, int prompt_tokens,
                                int completion_tokens) {
  rapidjson::StringBuffer b;
  rapidjson::Writer<rapidjson::StringBuffer> w(b);
  w.StartObject();
  w.Key("id");
  w.String("chatcmpl-test");
  w.Key("object");
  w.String("chat.completion");
  w.Key("choices");
  w.StartArray();
  for (size_t i = 0; i < choices.size(); ++i) {
    w.StartObject();
    w.Key("index");
    w.Int(static_cast<int>(i));
    w.Key("message");
    w.StartObject();
    w.Key("role");
    w.String("assistant");
    w.Key("content");
    w.String(choices[i].c_str(), static_cast<rapidjson::SizeType>(choices[i].size()));
    w.EndObject();
    w.Key("finish_reason");
    w.String("stop");
    w.EndObject();
  }
  w.EndArray();
  w.Key("usage");
  w.StartObject();
  w.Key("prompt_tokens");
  w.Int(prompt_tokens);
  w.Key("completion_tokens");
  w.Int(completion_tokens);
  w.Key("total_tokens");
  w.Int(prompt_tokens + completion_tokens);
  w.EndObject();
  w.EndObject();
  HttpReply r;
  r.headers.push_back({"Content-Type", "application/json"});
  r.body.assign(b.GetString(), b.GetSize());
  return r;
}

HttpReply error_reply(int status, const std::string& message, const std::string& code,
                      const std::string& retry_after) {
  rapidjson::StringBuffer b;
  rapidjson::Writer<rapidjson::StringBuffer> w(b);
  w.StartObject();
  w.Key("error");
  w.StartObject();
  w.Key("message");
  w.String(message.c_str());
  w.Key("type");
  w.String(code.empty() ? "error" : code.c_str());
  w.Key("code");
  if (code.empty())
    w.Null();
  else
    w.String(code.c_str());
  w.EndObject();
  w.EndObject();
  HttpReply r;
  r.status = status;
  r.headers.push_back({"Content-Type", "application/json"});
  if (!retry_after.empty()) r.headers.push_back({"Retry-After", retry_after});
  r.body.assign(b.GetString(), b.GetSize());
  return r;
}

TestHttpServer::TestHttpServer(Handler default_handler)
    : default_handler_(std::move(default_handler)) {
  if (!default_handler_)
    default_handler_ = [](const HttpRequest&) { return chat_completion_reply({"ok"}); };
  listen_fd_ = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (listen_fd_ < 0) throw std::runtime_error("test server: socket() failed");
  int one = 1;
  ::setsockopt(listen_fd_, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  addr.sin_port = 0;  // ephemeral
  if (::bind(listen_fd_, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0 ||
      ::listen(listen_fd_, 16) != 0)
    throw std::runtime_error("test server: bind/listen failed");
  socklen_t len = sizeof addr;
  ::getsockname(listen_fd_, reinterpret_cast<sockaddr*>(&addr), &len);
  port_ = ntohs(addr.sin_port);
  if (::pipe(stop_pipe_) != 0) throw std::runtime_error("test server: pipe() failed");
  thread_ = std::thread([this] { serve(); });
}

TestHttpServer::~TestHttpServer() {
  char c = 'x';
  if (::write(stop_pipe_[1], &c, 1) < 0) {
  }
  if (thread_.joinable()) thread_.join();
  ::close(listen_fd_);
  ::close(stop_pipe_[0]);
  ::close(stop_pipe_[1]);
}

std::string TestHttpServer::base_url() const {
  return "http://127.0.0.1:" + std::to_string(port_) + "/v1";
}

void TestHttpServer::script(HttpReply reply) {
  std::lock_guard<std::mutex> lock(mutex_);
  script_.push_back(std::move(reply));
}

std::vector<HttpRequest> TestHttpServer::requests() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return requests_;
}

int TestHttpServer::request_count() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return static_cast<int>(requests_.size());
}

void TestHttpServer::serve() {
  for (;;) {
    pollfd fds[2] = {{listen_fd_, POLLIN, 0}, {stop_pipe_[0], POLLIN, 0}};
    if (::poll(fds, 2, -1) < 0) continue;
    if (fds[1].revents) return;
    if (!(fds[0].revents & POLLIN)) continue;
    int client = ::accept4(listen_fd_, nullptr, nullptr, SOCK_CLOEXEC);
    if (client < 0) continue;
    handle(client);
    ::close(client);
  }
}

void TestHttpServer::handle(int client) {
  // Read the head, then Content-Length bytes of body.
  std::string data;
  size_t head_end = std::string::npos;
  char buf[8192];
  auto read_more = [&](int timeout_ms) {
    pollfd fds[2] = {{client, POLLIN, 0}, {stop_pipe_[0], POLLIN, 0}};
    if (::poll(fds, 2, timeout_ms) <= 0 || fds[1].revents) return false;
    ssize_t n = ::recv(client, buf, sizeof buf, 0);
    if (n <= 0) return false;
    data.append(buf, static_cast<size_t>(n));
    return true;
  };
  while ((head_end = data.find("\r\n\r\n")) == std::string::npos)
    if (!read_more(5000)) return;
  HttpRequest req;
  std::string head = data.substr(0, head_end);
  size_t line_end = head.find("\r\n");
  std::string request_line = head.substr(0, line_end);
  size_t sp1 = request_line.find(' '), sp2 = request_line.find(' ', sp1 + 1);
  req.method = request_line.substr(0, sp1);
  req.path = request_line.substr(sp1 + 1, sp2 - sp1 - 1);
  size_t pos = line_end == std::string::npos ? head.size() : line_end + 2;
  while (pos < head.size()) {
    size_t e = head.find("\r\n", pos);
    if (e == std::string::npos) e = head.size();
    std::string h = head.substr(pos, e - pos);
    size_t colon = h.find(':');
    if (colon != std::string::npos)
      req.headers[lower(trim(h.substr(0, colon)))] = trim(h.substr(colon + 1));
    pos = e + 2;
  }
  if (req.headers.count("expect") && lower(req.headers["expect"]) == "100-continue")
    send_all(client, "HTTP/1.1 100 Continue\r\n\r\n");
  size_t length = req.headers.count("content-length")
                      ? std::strtoul(req.headers["content-length"].c_str(), nullptr, 10)
                      : 0;
  while (data.size() - (head_end + 4) < length)
    if (!read_more(5000)) return;
  req.body = data.substr(head_end + 4, length);

  HttpReply reply;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    requests_.push_back(req);
    if (script_next_ < script_.size()) {
      reply = script_[script_next_++];
    } else {
      reply = default_handler_(req);
    }
  }
  if (reply.close_without_reply) return;
  if (reply.hang) {
    // Wait until the client closes the connection (its timeout) or the server stops.
    for (;;) {
      pollfd fds[2] = {{client, POLLIN, 0}, {stop_pipe_[0], POLLIN, 0}};
      if (::poll(fds, 2, 30000) <= 0 || fds[1].revents) return;
      if (::recv(client, buf, sizeof buf, 0) <= 0) return;
    }
  }
  if (reply.delay_ms > 0) {
    pollfd stop{stop_pipe_[0], POLLIN, 0};
    ::poll(&stop, 1, reply.delay_ms);
  }
  std::string out =
      "HTTP/1.1 " + std::to_string(reply.status) + " " + reason_phrase(reply.status) + "\r\n";
  for (const auto& [name, value] : reply.headers) out += name + ": " + value + "\r\n";
  out += "Content-Length: " + std::to_string(reply.body.size()) + "\r\nConnection: close\r\n\r\n";
  out += reply.body;
  send_all(client, out);
}

}  // namespace curricullm::testing
