#include "mocap/ops/field_network.h"

#include <fcntl.h>
#include <sched.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <stdexcept>

#include "mocap/ops/site_config.h"
#include "mocap/ops/supervisor.h"

namespace mocap::ops {

void FieldNetwork::Run(const std::vector<std::string>& argv) const {
  std::string out;
  const int rc = RunCapture(argv, &out, 20);
  if (rc != 0) throw std::runtime_error("field network: " + CommandLine(argv) + ": exit " + std::to_string(rc) + ": " + out);
}

namespace {
// A process that keeps a namespace alive: this one (stay) or a new one (unshare). Dies with us.
pid_t Holder(bool new_namespace) {
  int ready[2];
  if (pipe(ready) != 0) throw std::runtime_error("field network: pipe failed");
  const pid_t pid = fork();
  if (pid < 0) throw std::runtime_error("field network: fork failed");
  if (pid == 0) {
    prctl(PR_SET_PDEATHSIG, SIGKILL);
    close(ready[0]);
    const char ok = !new_namespace || unshare(CLONE_NEWNET) == 0 ? 1 : 0;
    if (write(ready[1], &ok, 1) != 1) _exit(1);
    close(ready[1]);
    for (;;) pause();
  }
  close(ready[1]);
  char ok = 0;
  const bool got = read(ready[0], &ok, 1) == 1;
  close(ready[0]);
  if (!got || !ok) {
    kill(pid, SIGKILL);
    waitpid(pid, nullptr, 0);
    throw std::runtime_error("field network: unshare(CLONE_NEWNET) failed (root needed)");
  }
  return pid;
}
}  // namespace

FieldNetwork::FieldNetwork(std::string bridge) : bridge_(std::move(bridge)) {
  // The bridge's namespace must outlive our leaving it (Enter): a namespace no process is in goes,
  // and every veth on its bridge with it.
  switch_holder_ = Holder(false);
  Run({"ip", "link", "add", bridge_, "type", "bridge"});
  Run({"ip", "link", "set", bridge_, "up"});
}

FieldNetwork::~FieldNetwork() {
  for (const Host& h : hosts_) {
    kill(h.holder, SIGKILL);
    waitpid(h.holder, nullptr, 0);
  }
  kill(switch_holder_, SIGKILL);  // (the bridge goes with its namespace)
  waitpid(switch_holder_, nullptr, 0);
}

const FieldNetwork::Host& FieldNetwork::AddHost(const std::string& name, const std::string& ip) {
  const pid_t pid = Holder(true);
  Host h;
  h.name = name;
  h.ip = ip;
  h.holder = pid;
  h.netns = "/proc/" + std::to_string(pid) + "/ns/net";
  hosts_.push_back(h);
  const std::string veth = "vf" + std::to_string(hosts_.size());  // this end, on the bridge
  Run(InSwitch({"ip", "link", "add", veth, "type", "veth", "peer", "name", "eth0", "netns", std::to_string(pid)}));
  Run(InSwitch({"ip", "link", "set", veth, "master", bridge_}));
  Run(InSwitch({"ip", "link", "set", veth, "up"}));
  Run(In(name, {"ip", "link", "set", "lo", "up"}));
  Run(In(name, {"ip", "route", "add", "224.0.0.0/4", "dev", "lo"}));
  Run(In(name, {"ip", "addr", "add", ip + "/24", "brd", "+", "dev", "eth0"}));
  Run(In(name, {"ip", "link", "set", "eth0", "up"}));
  return hosts_.back();
}

const FieldNetwork::Host& FieldNetwork::host(const std::string& name) const {
  for (const Host& h : hosts_)
    if (h.name == name) return h;
  throw std::invalid_argument("field network: no host '" + name + "'");
}

std::vector<std::string> FieldNetwork::InSwitch(std::vector<std::string> argv) const {
  std::vector<std::string> a = {"nsenter", "--net=/proc/" + std::to_string(switch_holder_) + "/ns/net", "--"};
  a.insert(a.end(), argv.begin(), argv.end());
  return a;
}

std::vector<std::string> FieldNetwork::In(const std::string& name, std::vector<std::string> argv) const {
  std::vector<std::string> a = {"nsenter", "--net=" + host(name).netns, "--"};
  a.insert(a.end(), argv.begin(), argv.end());
  return a;
}

void FieldNetwork::SetLoss(const std::string& name, double fraction) {
  if (!(fraction >= 0 && fraction <= 1)) throw std::invalid_argument("field network: loss must be in 0..1");
  const long pct = std::lround(100 * fraction);
  // One nft transaction (the old rules go and the new come at once: no moment without either).
  std::string script = "add table inet mocaploss; flush table inet mocaploss";
  if (pct > 0) {
    const std::string some = pct < 100 ? " numgen random mod 100 lt " + std::to_string(pct) : "";  // (100%: every packet)
    script += "; add chain inet mocaploss out { type filter hook output priority 0; }"
              "; add chain inet mocaploss in { type filter hook input priority 0; }"
              "; add rule inet mocaploss out oifname \"eth0\"" + some + " drop"
              "; add rule inet mocaploss in iifname \"eth0\"" + some + " drop";
  }
  Run(In(name, {"nft", script}));
}

bool FieldNetwork::TuneTcpForRadio(const std::string& name, int rto_min_ms, int rto_max_ms) {
  // (A kernel without the settings keeps its own: the site works, it recovers more slowly.)
  bool ok = true;
  for (const std::string& kv : {"net.ipv4.tcp_rto_min_us=" + std::to_string(rto_min_ms * 1000),
                                "net.ipv4.tcp_rto_max_ms=" + std::to_string(rto_max_ms)}) {
    std::string out;
    ok = RunCapture(In(name, {"sysctl", "-q", "-w", kv}), &out, 10) == 0 && ok;
  }
  return ok;
}

void FieldNetwork::SetLinkUp(const std::string& name, bool up) { Run(In(name, {"ip", "link", "set", "eth0", up ? "up" : "down"})); }

void FieldNetwork::Enter(const std::string& name) const {
  const int fd = open(host(name).netns.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) throw std::runtime_error("field network: cannot open " + host(name).netns);
  const int r = setns(fd, CLONE_NEWNET);
  close(fd);
  if (r != 0) throw std::runtime_error("field network: setns into " + name + " failed");
}

}  // namespace mocap::ops

#include <sys/stat.h>

#include <fstream>
#include <sstream>

namespace mocap::ops {

std::string MosquittoAcl(const std::string& site, const std::vector<std::string>& wearers) {
  std::ostringstream o;
  o << "# mosquitto ACL of site " << site << " (written by mocap): only the base commands.\n"
    << "user base\ntopic readwrite mocap/" << site << "/#\n";
  for (const auto& w : wearers)
    o << "\nuser body-" << w << "\ntopic write mocap/" << site << "/up/" << w << "/#\ntopic read mocap/" << site << "/down/" << w
      << "/#\ntopic read mocap/" << site << "/down/_all/#\n";
  return o.str();
}

namespace {

std::string RandomHex(size_t bytes) {
  std::ifstream r("/dev/urandom", std::ios::binary);
  std::string raw(bytes, '\0');
  if (!r.read(raw.data(), static_cast<std::streamsize>(bytes))) throw std::runtime_error("cannot read /dev/urandom");
  static const char* hex = "0123456789abcdef";
  std::string out;
  for (unsigned char c : raw) out += {hex[c >> 4], hex[c & 15]};
  return out;
}

void WriteSecret(const std::string& path, const std::string& text) {
  const int fd = open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0600);
  if (fd < 0) throw std::runtime_error("cannot write " + path);
  fchmod(fd, 0600);
  const ssize_t n = write(fd, text.data(), text.size());
  close(fd);
  if (n != static_cast<ssize_t>(text.size())) throw std::runtime_error("cannot write " + path);
}

void Must(const std::vector<std::string>& argv) {
  std::string out;
  const int rc = RunCapture(argv, &out, 60);
  if (rc != 0) throw std::runtime_error(CommandLine(argv) + ": exit " + std::to_string(rc) + ": " + out);
}

}  // namespace

FieldCredentials MakeFieldCredentials(const std::string& dir, const std::string& site, const std::vector<std::string>& wearers,
                                      const std::string& broker_ip, int port) {
  FieldCredentials c;
  c.dir = dir;
  mkdir(dir.c_str(), 0700);
  const std::string d = dir + "/";
  // A CA of this site's own, and the broker's certificate for its address.
  Must({"openssl", "req", "-x509", "-newkey", "rsa:2048", "-nodes", "-days", "30", "-subj", "/CN=mocap-field-ca", "-keyout",
        d + "ca.key", "-out", d + "ca.crt"});
  Must({"openssl", "req", "-newkey", "rsa:2048", "-nodes", "-subj", "/CN=" + broker_ip, "-keyout", d + "broker.key", "-out",
        d + "broker.csr"});
  std::ofstream(d + "san.ext") << "subjectAltName=IP:" << broker_ip << "\n";
  Must({"openssl", "x509", "-req", "-in", d + "broker.csr", "-CA", d + "ca.crt", "-CAkey", d + "ca.key", "-CAcreateserial", "-days",
        "30", "-extfile", d + "san.ext", "-out", d + "broker.crt"});
  chmod((d + "ca.key").c_str(), 0600);
  chmod((d + "broker.key").c_str(), 0600);
  c.ca_cert = d + "ca.crt";
  // A credential per body computer and the base's.
  std::vector<std::pair<std::string, std::string>> users = {{"base", ""}};
  for (const auto& w : wearers) users.push_back({"body-" + w, w});
  bool first = true;
  for (const auto& [user, wearer] : users) {
    const std::string pw = RandomHex(16), file = d + user + ".pw";
    WriteSecret(file, pw + "\n");
    std::vector<std::string> a = {"mosquitto_passwd", "-b", d + "passwd", user, pw};
    if (first) a.insert(a.begin() + 1, "-c");
    first = false;
    Must(a);
    c.password[user] = pw;
    if (wearer.empty()) {
      c.base_password_file = file;
    } else {
      c.body_user[wearer] = user;
      c.body_password_file[wearer] = file;
    }
  }
  chmod((d + "passwd").c_str(), 0600);
  std::ofstream(d + "acl") << MosquittoAcl(site, wearers);
  c.broker_conf = d + "mosquitto.conf";
  std::ofstream(c.broker_conf) << "# mosquitto for the field demo (written by mocap); see link/examples/mosquitto.conf\n"
                               << "user root\nper_listener_settings false\nlistener " << port << " " << broker_ip << "\n"
                               << "cafile " << d << "ca.crt\ncertfile " << d << "broker.crt\nkeyfile " << d << "broker.key\n"
                               << "tls_version tlsv1.2\nallow_anonymous false\npassword_file " << d << "passwd\nacl_file " << d
                               << "acl\nmax_connections 500\nmax_packet_size 262144\nmax_inflight_messages 100\n"
                               << "max_queued_messages 1000\nmax_queued_bytes 10000000\npersistence false\nset_tcp_nodelay true\n"
                               << "log_dest stdout\nlog_type error\nlog_type warning\nlog_type notice\nlog_type information\n";
  c.site_key = d + "site.key";
  WriteSecret(c.site_key, RandomHex(32) + "\n");
  return c;
}

}  // namespace mocap::ops
