// Transport security against a real in-process flocd: TLS and mutual TLS
// with certificates made at test time by the openssl CLI (a CA, a server
// certificate for 127.0.0.1, a client certificate, and an unrelated CA), and
// the plaintext rule for non-loopback addresses.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstdlib>
#include <string>

#include "absl/strings/str_cat.h"
#include "sdk/floc_client.h"
#include "server/options.h"
#include "tests/integration/test_env.h"

namespace floc::testing {
namespace {

using sdk::FlocClient;
using sdk::TlsFiles;

class TlsTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new TempDir();
    ok_ = MakeTestCertificates(dir_->path());
  }
  static void TearDownTestSuite() {
    delete dir_;
    dir_ = nullptr;
  }
  void SetUp() override {
    if (!ok_) GTEST_SKIP() << "openssl could not make test certificates (see openssl.log)";
  }
  static std::string File(const std::string& name) { return dir_->path() + "/" + name; }

  std::unique_ptr<server::FlocServer> Start(bool mutual) {
    v1::ServerOptions o = TestServerOptions(data_.path());
    o.mutable_tls()->set_cert_file(File("server.pem"));
    o.mutable_tls()->set_key_file(File("server.key"));
    if (mutual) o.mutable_tls()->set_client_ca_file(File("ca.pem"));
    return StartServer(o);
  }
  // ListFloorplans over a connection with 'tls' (all empty = plaintext).
  static absl::Status Call(const std::string& address, const TlsFiles& tls) {
    auto credentials = sdk::ChannelCredentialsFor(tls);
    if (!credentials.ok()) return credentials.status();
    FlocClient c(address, std::chrono::seconds(5), *credentials);
    return c.ListFloorplans().status();
  }

  static TempDir* dir_;
  static bool ok_;
  TempDir data_;
};
TempDir* TlsTest::dir_ = nullptr;
bool TlsTest::ok_ = false;

TEST_F(TlsTest, TlsServesClientsThatTrustItsCa) {
  auto server = Start(/*mutual=*/false);
  ASSERT_NE(server, nullptr);
  const std::string a = server->address();
  EXPECT_TRUE(Call(a, {File("ca.pem"), "", ""}).ok());
  EXPECT_EQ(Call(a, {}).code(), absl::StatusCode::kUnavailable);  // plaintext client
  EXPECT_EQ(Call(a, {File("other.pem"), "", ""}).code(), absl::StatusCode::kUnavailable);
}

TEST_F(TlsTest, MutualTlsRequiresAClientCertificateFromItsCa) {
  auto server = Start(/*mutual=*/true);
  ASSERT_NE(server, nullptr);
  const std::string a = server->address();
  EXPECT_TRUE(Call(a, {File("ca.pem"), File("client.pem"), File("client.key")}).ok());
  EXPECT_EQ(Call(a, {File("ca.pem"), "", ""}).code(), absl::StatusCode::kUnavailable);
  // A client certificate that the server's client CA did not sign.
  EXPECT_EQ(Call(a, {File("ca.pem"), File("other.pem"), File("other.key")}).code(),
            absl::StatusCode::kUnavailable);
}

TEST_F(TlsTest, BadTransportSettingsStopStartupWithTheField) {
  v1::ServerOptions o = TestServerOptions(data_.path());
  o.set_listen_address("0.0.0.0:0");
  absl::Status s = server::ValidateServerOptions(o);
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(s.message()), ::testing::HasSubstr("allow_plaintext"));
  o.set_allow_plaintext(true);
  EXPECT_TRUE(server::ValidateServerOptions(o).ok());
  o = TestServerOptions(data_.path());
  o.mutable_tls()->set_cert_file(File("server.pem"));  // no key
  EXPECT_THAT(std::string(server::ValidateServerOptions(o).message()),
              ::testing::HasSubstr("tls.key_file"));
  o.mutable_tls()->set_key_file(File("missing.key"));
  auto started = server::FlocServer::Start(o);
  ASSERT_FALSE(started.ok());
  EXPECT_THAT(std::string(started.status().message()), ::testing::HasSubstr("missing.key"));
}

}  // namespace
}  // namespace floc::testing
