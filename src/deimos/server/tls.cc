// TLS for deimos serve: a self-signed certificate made at start-up, or the operator's own.
#include <openssl/pem.h>
#include <openssl/x509v3.h>

#include <boost/asio/ip/address.hpp>
#include <cstdio>
#include <ctime>
#include <optional>

#include "deimos/server/server_impl.h"

namespace deimos::server {

namespace net = boost::asio;

Result<SelfSignedCertificate> MakeSelfSignedCertificate(const std::vector<std::string>& hosts) {
  auto fail = [](const char* what) { return Error{ErrorCode::kIo, std::string("making a self-signed certificate: ") + what}; };
  EVP_PKEY* key = EVP_EC_gen("P-256");
  if (!key) return fail("EC key generation failed");
  X509* cert = X509_new();
  SelfSignedCertificate out;
  std::optional<Error> error;
  do {
    if (!cert) { error = fail("X509_new failed"); break; }
    X509_set_version(cert, 2);
    ASN1_INTEGER_set(X509_get_serialNumber(cert), static_cast<long>(std::time(nullptr)));
    X509_gmtime_adj(X509_getm_notBefore(cert), -3600);
    X509_gmtime_adj(X509_getm_notAfter(cert), 365L * 24 * 3600);
    X509_set_pubkey(cert, key);
    X509_NAME* name = X509_get_subject_name(cert);
    X509_NAME_add_entry_by_txt(name, "O", MBSTRING_ASC, reinterpret_cast<const unsigned char*>("Deimos"), -1, -1, 0);
    X509_NAME_add_entry_by_txt(name, "CN", MBSTRING_ASC, reinterpret_cast<const unsigned char*>(hosts.empty() ? "localhost" : hosts[0].c_str()), -1, -1, 0);
    X509_set_issuer_name(cert, name);
    std::string san;
    for (const std::string& h : hosts) {
      boost::system::error_code ec;
      net::ip::make_address(h, ec);
      san += (san.empty() ? "" : ",") + std::string(ec ? "DNS:" : "IP:") + h;
    }
    if (!san.empty()) {
      X509V3_CTX ctx;
      X509V3_set_ctx_nodb(&ctx);
      X509V3_set_ctx(&ctx, cert, cert, nullptr, nullptr, 0);
      X509_EXTENSION* ext = X509V3_EXT_conf_nid(nullptr, &ctx, NID_subject_alt_name, san.c_str());
      if (!ext) { error = fail("bad subject alternative name"); break; }
      X509_add_ext(cert, ext, -1);
      X509_EXTENSION_free(ext);
    }
    if (!X509_sign(cert, key, EVP_sha256())) { error = fail("signing failed"); break; }
    auto pem = [](auto write) {
      BIO* bio = BIO_new(BIO_s_mem());
      write(bio);
      char* data = nullptr;
      const long n = BIO_get_mem_data(bio, &data);
      std::string text(data, static_cast<size_t>(n));
      BIO_free(bio);
      return text;
    };
    out.cert_pem = pem([&](BIO* b) { PEM_write_bio_X509(b, cert); });
    out.key_pem = pem([&](BIO* b) { PEM_write_bio_PrivateKey(b, key, nullptr, nullptr, 0, nullptr, nullptr); });
    unsigned char md[EVP_MAX_MD_SIZE];
    unsigned int len = 0;
    X509_digest(cert, EVP_sha256(), md, &len);
    char hex[4];
    for (unsigned i = 0; i < len; ++i) {
      std::snprintf(hex, sizeof hex, i ? ":%02X" : "%02X", md[i]);
      out.fingerprint += hex;
    }
  } while (false);
  X509_free(cert);
  EVP_PKEY_free(key);
  if (error) return *error;
  return out;
}

bool IsLoopback(const std::string& address) {
  if (address == "localhost") return true;
  boost::system::error_code ec;
  const auto a = net::ip::make_address(address, ec);
  return !ec && a.is_loopback();
}

namespace internal {

Result<std::unique_ptr<net::ssl::context>> MakeTlsContext(const ServerOptions& options, std::string& fingerprint) {
  auto ctx = std::make_unique<net::ssl::context>(net::ssl::context::tls_server);
  ctx->set_options(net::ssl::context::default_workarounds | net::ssl::context::no_sslv2 | net::ssl::context::no_sslv3 |
                   net::ssl::context::no_tlsv1 | net::ssl::context::no_tlsv1_1);
  boost::system::error_code ec;
  if (options.tls_self_signed) {
    std::vector<std::string> hosts = {"localhost", "127.0.0.1"};
    if (!IsLoopback(options.bind) && options.bind != "0.0.0.0" && options.bind != "::") hosts.push_back(options.bind);
    auto cert = MakeSelfSignedCertificate(hosts);
    if (!cert.ok()) return cert.error();
    ctx->use_certificate_chain(net::buffer(cert->cert_pem), ec);
    if (!ec) ctx->use_private_key(net::buffer(cert->key_pem), net::ssl::context::pem, ec);
    fingerprint = cert->fingerprint;
  } else {
    ctx->use_certificate_chain_file(options.tls_cert.string(), ec);
    if (ec) return InvalidInput("--tls-cert " + options.tls_cert.string() + ": " + ec.message());
    ctx->use_private_key_file(options.tls_key.string(), net::ssl::context::pem, ec);
    if (ec) return InvalidInput("--tls-key " + options.tls_key.string() + ": " + ec.message());
  }
  if (ec) return Error{ErrorCode::kIo, "TLS: " + ec.message()};
  return ctx;
}

}  // namespace internal
}  // namespace deimos::server
