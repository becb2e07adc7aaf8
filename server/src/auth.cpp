#include "auth.hpp"

#include <cctype>
#include <stdexcept>

namespace ehatune::server::detail {

bool constant_time_equal(std::string_view a, std::string_view b) {
  // Every byte of b is compared with a byte of a (cycled), so neither an early mismatch nor the
  // length of a shows in the time taken.
  volatile unsigned char diff = a.size() == b.size() ? 0 : 1;
  if (a.empty()) return b.empty();
  for (std::size_t i = 0; i < b.size(); ++i) {
    diff = static_cast<unsigned char>(
        diff | (static_cast<unsigned char>(a[i % a.size()]) ^ static_cast<unsigned char>(b[i])));
  }
  return diff == 0;
}

std::shared_ptr<const std::vector<std::string>> BearerAuth::current() const {
  const std::lock_guard lock(mutex_);
  return tokens_;
}

void BearerAuth::replace(std::vector<std::string> tokens) {
  if (tokens.empty() && enabled()) {
    throw std::invalid_argument("no tokens: authentication stays on with the tokens in force");
  }
  auto next = std::make_shared<const std::vector<std::string>>(std::move(tokens));
  const std::lock_guard lock(mutex_);
  tokens_ = std::move(next);
}

bool BearerAuth::protects(std::string_view path) {
  return path == "/v1" || path.starts_with("/v1/");
}

BearerAuth::Verdict BearerAuth::check(std::string_view authorization) const {
  const std::shared_ptr<const std::vector<std::string>> tokens = current();
  if (tokens->empty()) return Verdict::allowed;
  // RFC 6750: `Bearer` (any case), one or more spaces, the token.
  constexpr std::string_view kScheme = "bearer";
  if (authorization.size() <= kScheme.size()) return Verdict::missing;
  for (std::size_t i = 0; i < kScheme.size(); ++i) {
    if (std::tolower(static_cast<unsigned char>(authorization[i])) != kScheme[i]) {
      return Verdict::missing;
    }
  }
  std::string_view token = authorization.substr(kScheme.size());
  if (token.front() != ' ') return Verdict::missing;
  token.remove_prefix(token.find_first_not_of(' ') == std::string_view::npos
                          ? token.size()
                          : token.find_first_not_of(' '));
  while (!token.empty() && (token.back() == ' ' || token.back() == '\t')) token.remove_suffix(1);
  if (token.empty()) return Verdict::missing;
  bool match = false;
  for (const std::string& t : *tokens) match = constant_time_equal(t, token) || match;
  return match ? Verdict::allowed : Verdict::invalid;
}

}  // namespace ehatune::server::detail
