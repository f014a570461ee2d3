// A loopback HTTP/1.1 server for tests of the OpenAI-compatible client: plain POSIX sockets, one
// thread, one connection at a time, "Connection: close" after every reply.
//
// Replies are scripted: script() queues replies that are served in order, one per request; when
// the queue is empty the default handler answers (by default a chat completion with one choice
// "ok"). Faults are replies too: any status and headers (429 + Retry-After, 500, 401, ...), a
// malformed body, `hang` (read the request, never answer, until the client gives up or the
// server stops), `close_without_reply`. Every request received is recorded.
#pragma once

#include <atomic>
#include <functional>
#include <map>
#include <mutex>
#include <string>
#include <thread>
#include <utility>
#include <vector>

namespace curricullm::testing {

struct HttpRequest {
  std::string method;
  std::string path;
  std::map<std::string, std::string> headers;  // lower-case names
  std::string body;
};

struct HttpReply {
  int status = 200;
  std::vector<std::pair<std::string, std::string>> headers;
  std::string body;
  int delay_ms = 0;                  // wait before answering
  bool hang = false;                 // never answer
  bool close_without_reply = false;  // close the connection after reading the request
};

// {"id": ..., "choices": [{"index": i, "message": {"role": "assistant", "content": c_i}}, ...],
//  "usage": {prompt_tokens, completion_tokens, total_tokens}}
HttpReply chat_completion_reply(const std::vector<std::string>& choices, int prompt_tokens = 10,
                                int completion_tokens = 5);
// {"error": {"message": m, "type": type, "code": code}} with `status` (and Retry-After if set).
HttpReply error_reply(int status, const std::string& message, const std::string& code = "",
                      const std::string& retry_after = "");

class TestHttpServer {
 public:
  using Handler = std::function<HttpReply(const HttpRequest&)>;
  explicit TestHttpServer(Handler default_handler = {});
  ~TestHttpServer();
  TestHttpServer(const TestHttpServer&) = delete;
  TestHttpServer& operator=(const TestHttpServer&) = delete;

  int port() const { return port_; }
  // "http://127.0.0.1:PORT/v1"
  std::string base_url() const;
  void script(HttpReply reply);
  std::vector<HttpRequest> requests() const;
  int request_count() const;

 private:
  void serve();
  void handle(int client);

  Handler default_handler_;
  int listen_fd_ = -1;
  int stop_pipe_[2] = {-1, -1};
  int port_ = 0;
  std::thread thread_;
  mutable std::mutex mutex_;
  std::vector<HttpReply> script_;
  size_t script_next_ = 0;
  std::vector<HttpRequest> requests_;
};

}  // namespace curricullm::testing
