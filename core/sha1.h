#pragma once
// SHA-1 of bytes as 40 lower-case hex digits (OpenSSL's EVP underneath). Used for cache
// keys (tod's modelbase), run identities and content hashes in the experiment database.
#include <string>

namespace testbed {

// Throws std::runtime_error if OpenSSL fails (out of memory).
std::string Sha1Hex(const std::string& bytes);

}  // namespace testbed
