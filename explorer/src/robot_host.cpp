#include "vemx/explorer/robot_host.hpp"

#include <algorithm>

#include "vemx/common/errors.hpp"

namespace vemx::explorer {

void RobotHosts::add(std::unique_ptr<RobotHost> host) {
  for (auto& existing : hosts_)
    if (existing->info().kind == host->info().kind) {
      existing = std::move(host);
      return;
    }
  hosts_.push_back(std::move(host));
}

bool RobotHosts::has(const std::string& kind) const {
  return std::any_of(hosts_.begin(), hosts_.end(), [&](const auto& h) { return h->info().kind == kind; });
}

RobotHost& RobotHosts::get(const std::string& kind) const {
  for (const auto& host : hosts_)
    if (host->info().kind == kind) return *host;
  std::string known;
  for (const auto& host : hosts_) known += (known.empty() ? "" : ", ") + host->info().kind;
  throw FailedPrecondition("robot: this server does not drive '" + kind + "' robots (it drives: " + known +
                           "; its config's `robots` list says which it may drive)");
}

std::vector<std::string> RobotHosts::kinds() const {
  std::vector<std::string> out;
  for (const auto& host : hosts_) out.push_back(host->info().kind);
  return out;
}

std::vector<std::string> RobotHosts::capabilities() const {
  std::vector<std::string> out;
  for (const auto& host : hosts_)
    for (const std::string& c : host->info().capabilities)
      if (std::find(out.begin(), out.end(), c) == out.end()) out.push_back(c);
  return out;
}

std::vector<std::string> RobotHosts::worlds() const {
  std::vector<std::string> out;
  for (const auto& host : hosts_) out.insert(out.end(), host->info().worlds.begin(), host->info().worlds.end());
  return out;
}

HostedRun::HostedRun(RobotHost& host, TrialConfig config, std::optional<ModelCheckpoint> model) : hosted_(host.open(config, model)) {
  config.world = hosted_.world;
  trial_ = std::make_unique<Trial>(std::move(config), *hosted_.robot, std::move(hosted_.rooms), std::move(model), std::move(hosted_.baseline));
  trial_->set_rooms_source(hosted_.rooms_source);
  if (hosted_.view) add_view(*hosted_.view);
}

void HostedRun::add_view(HostedView& view) {
  view.attach(*trial_);
  trial_->add_observer(&view);
}

}  // namespace vemx::explorer
