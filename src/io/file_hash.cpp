#include "physface/io/file_hash.h"

#include <openssl/evp.h>

#include <fstream>
#include <memory>
#include <vector>

namespace physface {

Status sha256_file(const std::string& path, std::string* hex) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return Status::error(path + ": cannot be read");
  std::unique_ptr<EVP_MD_CTX, decltype(&EVP_MD_CTX_free)> ctx(EVP_MD_CTX_new(), &EVP_MD_CTX_free);
  if (!ctx || EVP_DigestInit_ex(ctx.get(), EVP_sha256(), nullptr) != 1) return Status::error("SHA-256 is unavailable");
  std::vector<char> chunk(1 << 16);
  while (in) {
    in.read(chunk.data(), static_cast<std::streamsize>(chunk.size()));
    if (in.gcount() > 0) EVP_DigestUpdate(ctx.get(), chunk.data(), static_cast<std::size_t>(in.gcount()));
  }
  if (in.bad()) return Status::error(path + ": read failed");
  unsigned char digest[EVP_MAX_MD_SIZE];
  unsigned int length = 0;
  EVP_DigestFinal_ex(ctx.get(), digest, &length);
  static const char* digits = "0123456789abcdef";
  hex->clear();
  for (unsigned int k = 0; k < length; ++k) {
    hex->push_back(digits[digest[k] >> 4]);
    hex->push_back(digits[digest[k] & 15]);
  }
  return Status::success();
}

}  // namespace physface
