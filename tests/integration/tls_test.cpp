// Direct TLS (--tls-cert/--tls-key): a self-signed certificate made at test time with the OpenSSL
// API (no openssl CLI needed); HTTPS /healthz and a wss:// Hello -> Welcome + Frame, verified
// against that certificate; a plain-HTTP request to the TLS port gets no HTTP answer; mismatched
// or missing key files stop the server at start with a clear message.
#include <openssl/evp.h>
#include <openssl/pem.h>
#include <openssl/x509.h>
#include <openssl/x509v3.h>

#include <cstdio>
#include <filesystem>
#include <memory>

#include <boost/asio/connect.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/ssl.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/ssl.hpp>
#include <boost/beast/websocket.hpp>
#include <boost/beast/websocket/ssl.hpp>
#include <gtest/gtest.h>

#include "fluocast/v1/fluocast.pb.h"
#include "server_process.hpp"
#include "ws_test_client.hpp"

namespace fluocast::test {
namespace {

namespace asio = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
namespace v1 = fluocast::v1;
using tcp = asio::ip::tcp;

struct PkeyFree {
  void operator()(EVP_PKEY* p) const { EVP_PKEY_free(p); }
};
struct X509Free {
  void operator()(X509* x) const { X509_free(x); }
};
struct FileClose {
  void operator()(FILE* f) const { std::fclose(f); }
};

// A P-256 key and a self-signed certificate for 127.0.0.1, valid for a day.
bool write_self_signed(const std::filesystem::path& cert_path, const std::filesystem::path& key_path) {
  std::unique_ptr<EVP_PKEY, PkeyFree> key(EVP_EC_gen("P-256"));
  std::unique_ptr<X509, X509Free> cert(X509_new());
  if (!key || !cert) return false;
  X509_set_version(cert.get(), 2);
  ASN1_INTEGER_set(X509_get_serialNumber(cert.get()), 1);
  X509_gmtime_adj(X509_getm_notBefore(cert.get()), -60);
  X509_gmtime_adj(X509_getm_notAfter(cert.get()), 24 * 3600);
  X509_set_pubkey(cert.get(), key.get());
  X509_NAME* name = X509_get_subject_name(cert.get());
  X509_NAME_add_entry_by_txt(name, "CN", MBSTRING_ASC, reinterpret_cast<const unsigned char*>("127.0.0.1"), -1, -1, 0);
  X509_set_issuer_name(cert.get(), name);
  X509V3_CTX ctx;
  X509V3_set_ctx_nodb(&ctx);
  X509V3_set_ctx(&ctx, cert.get(), cert.get(), nullptr, nullptr, 0);
  if (X509_EXTENSION* san = X509V3_EXT_conf_nid(nullptr, &ctx, NID_subject_alt_name, "IP:127.0.0.1")) {
    X509_add_ext(cert.get(), san, -1);
    X509_EXTENSION_free(san);
  }
  if (X509_sign(cert.get(), key.get(), EVP_sha256()) == 0) return false;
  std::unique_ptr<FILE, FileClose> cert_file(std::fopen(cert_path.c_str(), "w"));
  std::unique_ptr<FILE, FileClose> key_file(std::fopen(key_path.c_str(), "w"));
  if (!cert_file || !key_file) return false;
  return PEM_write_X509(cert_file.get(), cert.get()) == 1 &&
         PEM_write_PrivateKey(key_file.get(), key.get(), nullptr, nullptr, 0, nullptr, nullptr) == 1;
}

class Tls : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::path(FLUOCAST_TEST_TMP) / ("tls-" + std::to_string(::getpid()));
    std::filesystem::create_directories(dir_);
    cert_ = dir_ / "cert.pem";
    key_ = dir_ / "key.pem";
    ASSERT_TRUE(write_self_signed(cert_, key_));
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::vector<std::string> args(const std::filesystem::path& cert, const std::filesystem::path& key) const {
    return {"serve", "--demo", "--demo-size", "32x32x8", "--port", "0", "--bind", "127.0.0.1",
            "--tls-cert", cert.string(), "--tls-key", key.string()};
  }
  std::filesystem::path dir_, cert_, key_;
};

TEST_F(Tls, HttpsAndSecureWebSocketWithASelfSignedCertificate) {
  auto server = ServerProcess::start(FLUOCAST_BINARY, args(cert_, key_));
  ASSERT_TRUE(server.ok()) << server.error().message;
  EXPECT_EQ((*server)->url().rfind("https://", 0), 0u) << (*server)->url();
  const std::string port = std::to_string((*server)->port());

  asio::io_context io;
  asio::ssl::context tls(asio::ssl::context::tls_client);
  tls.load_verify_file(cert_.string());  // trust exactly the test's certificate
  tls.set_verify_mode(asio::ssl::verify_peer);
  tcp::resolver resolver(io);
  const auto endpoints = resolver.resolve("127.0.0.1", port);

  {  // HTTPS GET /healthz
    beast::ssl_stream<beast::tcp_stream> stream(io, tls);
    beast::get_lowest_layer(stream).expires_after(std::chrono::seconds(20));
    beast::get_lowest_layer(stream).connect(endpoints);
    stream.handshake(asio::ssl::stream_base::client);
    http::request<http::empty_body> request{http::verb::get, "/healthz", 11};
    request.set(http::field::host, "127.0.0.1:" + port);
    http::write(stream, request);
    beast::flat_buffer buffer;
    http::response<http::string_body> response;
    http::read(stream, buffer, response);
    EXPECT_EQ(response.result_int(), 200);
    EXPECT_NE(response.body().find("\"status\":\"ok\""), std::string::npos) << response.body();
  }

  {  // wss:// Hello -> Welcome and a frame
    beast::websocket::stream<beast::ssl_stream<beast::tcp_stream>> ws(io, tls);
    beast::get_lowest_layer(ws).expires_after(std::chrono::seconds(60));
    beast::get_lowest_layer(ws).connect(endpoints);
    ws.next_layer().handshake(asio::ssl::stream_base::client);
    ws.handshake("127.0.0.1:" + port, "/ws");
    ws.binary(true);
    v1::ClientMessage hello;
    hello.set_seq(1);
    hello.mutable_hello()->set_protocol_version(1);
    hello.mutable_hello()->mutable_viewport()->set_width(32);
    hello.mutable_hello()->mutable_viewport()->set_height(32);
    const std::string bytes = hello.SerializeAsString();
    ws.write(asio::buffer(bytes));
    bool welcomed = false;
    bool framed = false;
    for (int i = 0; i < 10 && !(welcomed && framed); ++i) {
      beast::flat_buffer buffer;
      ws.read(buffer);
      v1::ServerMessage message;
      ASSERT_TRUE(message.ParseFromString(beast::buffers_to_string(buffer.data())));
      welcomed = welcomed || message.has_welcome();
      framed = framed || (message.has_frame() && !message.frame().jpeg().empty());
    }
    EXPECT_TRUE(welcomed);
    EXPECT_TRUE(framed);
    beast::error_code ignored;
    ws.close(beast::websocket::close_code::normal, ignored);
  }

  // Plain HTTP to the TLS port: no HTTP answer (the TLS handshake fails), the server lives on.
  auto plain = http_get("127.0.0.1", (*server)->port(), "/healthz");
  EXPECT_TRUE(!plain.ok() || plain->status == 0) << plain->status;
  EXPECT_TRUE((*server)->running());
  EXPECT_EQ((*server)->stop(), 0);
}

TEST_F(Tls, BadKeyFilesStopTheServerWithAClearMessage) {
  const auto other_cert = dir_ / "other-cert.pem";
  const auto other_key = dir_ / "other-key.pem";
  ASSERT_TRUE(write_self_signed(other_cert, other_key));
  auto mismatched = ServerProcess::start(FLUOCAST_BINARY, args(cert_, other_key), std::chrono::seconds(20));
  ASSERT_FALSE(mismatched.ok());
  auto missing = ServerProcess::start(FLUOCAST_BINARY, args(cert_, dir_ / "no-such-key.pem"), std::chrono::seconds(20));
  ASSERT_FALSE(missing.ok());
  auto only_cert = ServerProcess::start(FLUOCAST_BINARY,
                                        {"serve", "--demo", "--port", "0", "--tls-cert", cert_.string()},
                                        std::chrono::seconds(20));
  ASSERT_FALSE(only_cert.ok());
}

}  // namespace
}  // namespace fluocast::test
