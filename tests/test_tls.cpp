// TLS of the service (issue 9): `tls-cert`/`tls-key` put the HTTP front behind TLS; the client
// takes https:// URLs and checks the server's certificate against ClientOptions::ca_file. A
// throw-away self-signed certificate for 127.0.0.1 is made with the `openssl` command in the
// test's own directory; a small job runs over TLS and follows its event stream there.

#include <gtest/gtest.h>

#include <cstdlib>

#include "ehatune/client/client.hpp"
#include "server_test_support.hpp"
#include "store_test_support.hpp"

namespace ehatune::test {
namespace {

/// A self-signed certificate and its key for IP 127.0.0.1, valid for a day.
struct Certificate {
  std::string cert;
  std::string key;
};

Certificate make_certificate(const TempDir& dir) {
  Certificate c{dir.file("cert.pem"), dir.file("key.pem")};
  const std::string command =
      "openssl req -x509 -newkey rsa:2048 -nodes -days 1 -subj /CN=127.0.0.1 -addext "
      "subjectAltName=IP:127.0.0.1 -keyout '" +
      c.key + "' -out '" + c.cert + "' > '" + dir.file("openssl.log") + "' 2>&1";
  const int status = std::system(command.c_str());
  EXPECT_EQ(status, 0) << command << "\n" << read_bytes(dir.file("openssl.log"));
  return c;
}

server::ServerConfig tls_config(const Certificate& c) {
  server::ServerConfig config = test_config();
  config.tls_cert = c.cert;
  config.tls_key = c.key;
  return config;
}

TEST(Tls, AJobRunsOverHttpsWithTheServersCertificateCheckedAgainstTheCaFile) {
  TempDir dir;
  const Certificate cert = make_certificate(dir);
  TestServer server(tls_config(cert));
  const std::string url = "https://127.0.0.1:" + std::to_string(server.port());

  client::ClientOptions options;
  options.ca_file = cert.cert;  // self-signed: the certificate is its own CA
  options.timeout = std::chrono::seconds(60);
  const client::Client c(url, options);
  const auto job = c.submit(small_spec(3, 3, 0.02));
  ASSERT_TRUE(job) << job.error().describe();
  std::vector<std::size_t> seen;
  client::WaitOptions wait;
  wait.on_progress = [&](const client::IterationProgress& p) { seen.push_back(p.iteration); };
  const auto done = c.wait(job->id, wait);  // the event stream, over TLS
  ASSERT_TRUE(done) << done.error().describe();
  EXPECT_EQ(done->status, client::JobState::succeeded);
  EXPECT_EQ(seen, (std::vector<std::size_t>{1, 2, 3}));
  const auto result = c.result(job->id);
  ASSERT_TRUE(result) << result.error().describe();
  EXPECT_EQ(result->history.size(), 3u);
  EXPECT_EQ(result->stop_reason, "iterations");
}

TEST(Tls, AnUnknownCertificateOrPlainHttpGetsNoAnswer) {
  TempDir dir;
  const Certificate cert = make_certificate(dir);
  TempDir other_dir;
  const Certificate other = make_certificate(other_dir);
  TestServer server(tls_config(cert));
  const std::string port = std::to_string(server.port());

  client::ClientOptions options;
  options.retry.max_attempts = 1;
  options.timeout = std::chrono::seconds(10);
  options.ca_file = other.cert;  // not the server's
  const auto wrong = client::Client("https://127.0.0.1:" + port, options).ready();
  ASSERT_FALSE(wrong);
  EXPECT_EQ(wrong.error().kind, client::ErrorKind::transport) << wrong.error().describe();
  EXPECT_EQ(wrong.error().code, "ssl_server_verification") << wrong.error().describe();

  options.ca_file.clear();
  const auto plain = client::Client("http://127.0.0.1:" + port, options).ready();
  EXPECT_FALSE(plain) << "a plain request was answered on the TLS port";

  options.ca_file = dir.file("missing.pem");
  EXPECT_THROW(client::Client("https://127.0.0.1:" + port, options), std::invalid_argument);
}

TEST(Tls, ACertificateThatCannotBeReadIsRefusedAtStart) {
  TempDir dir;
  const Certificate cert = make_certificate(dir);
  server::ServerConfig config = tls_config(cert);
  config.tls_key = dir.file("missing-key.pem");
  try {
    server::Service service(config);
    ADD_FAILURE() << "a missing key was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("tls-key"), std::string::npos) << e.what();
  }
  config.tls_key.clear();
  EXPECT_THROW(server::validate(config), std::invalid_argument);  // a certificate without a key
}

}  // namespace
}  // namespace ehatune::test
