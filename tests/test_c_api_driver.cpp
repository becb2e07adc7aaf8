// Runs the C test of the C interface (test_c_api.c, compiled as C) against the real service,
// started in-process on an ephemeral loopback port.

#include "server_test_support.hpp"

extern "C" int run_c_api_test(const char* url, const char* down_url);

namespace ehatune::test {
namespace {

/// A port nothing listens on: bound, then closed.
int closed_port() {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  EXPECT_EQ(::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr), 0);
  socklen_t len = sizeof addr;
  ::getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len);
  ::close(fd);
  return ntohs(addr.sin_port);
}

TEST(CApi, SubmitWaitResultAndErrorsFromC) {
  TestServer server;
  const std::string down = "http://127.0.0.1:" + std::to_string(closed_port());
  EXPECT_EQ(run_c_api_test(server.base_url().c_str(), down.c_str()), 0)
      << "see the failed checks above";
}

}  // namespace
}  // namespace ehatune::test
