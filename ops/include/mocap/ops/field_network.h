#pragma once
// A field site on one machine (I/O: namespaces, veth, ip, nft; needs root; used by mocap-demo
// --field): each host -- a body computer, the base station, an intruder -- is a network namespace
// of its own with loopback (a multicast route on it: each host's LCM group stays on the host) and
// eth0 at 10.x.y.z/24, joined through a Linux bridge in the calling process's namespace, as the
// radio network joins them. Radio loss is an nft rule in a host's namespace dropping a fraction
// of its eth0 packets each way (`numgen random`; tc netem is not on every kernel).
// Call it only inside a private namespace (IsolateNetwork): the bridge has no way out.
#include <sys/types.h>

#include <map>
#include <string>
#include <vector>

namespace mocap::ops {

class FieldNetwork {
 public:
  /// Creates the bridge `bridge` (up, no address) in this namespace. Throws std::runtime_error
  /// naming the command that failed.
  explicit FieldNetwork(std::string bridge = "mocapfield0");
  /// Every host's namespace goes (its holder is killed; what still runs in it keeps it).
  ~FieldNetwork();
  FieldNetwork(const FieldNetwork&) = delete;
  FieldNetwork& operator=(const FieldNetwork&) = delete;

  struct Host {
    std::string name, ip;
    pid_t holder = -1;  // a process that keeps the namespace (dies with us)
    std::string netns;  // /proc/<holder>/ns/net
  };
  /// A new host: a namespace, lo up with 224.0.0.0/4 on it, eth0 at ip/24 on the bridge.
  const Host& AddHost(const std::string& name, const std::string& ip);
  const Host& host(const std::string& name) const;

  /// Drops `fraction` (0..1, in steps of 1%) of the host's eth0 packets each way; 0 = none.
  void SetLoss(const std::string& name, double fraction);
  /// What a host on a lossy radio link should set (link/README.md, "Lossy links"): TCP's shortest
  /// retransmission timeout (Linux: 200 ms, made for the internet) and its longest (120 s: a link
  /// back after an outage would wait that long) for every connection of the host, handshakes
  /// included (sysctl in its namespace; Linux 6.11+ / 6.15+). False when the kernel has not both.
  bool TuneTcpForRadio(const std::string& name, int rto_min_ms = 20, int rto_max_ms = 1000);
  /// The link up or down (the radio out of range): eth0's carrier, as the host sees it.
  void SetLinkUp(const std::string& name, bool up);

  /// argv run inside the host's namespace (nsenter --net=...).
  std::vector<std::string> In(const std::string& name, std::vector<std::string> argv) const;
  /// Moves the calling thread into the host's namespace (setns): what it opens from now is there.
  void Enter(const std::string& name) const;

 private:
  void Run(const std::vector<std::string>& argv) const;
  std::vector<std::string> InSwitch(std::vector<std::string> argv) const;  // the bridge's namespace
  std::string bridge_;
  pid_t switch_holder_ = -1;
  std::vector<Host> hosts_;
};

/// The mosquitto ACL of a site (mocap-bridge --site SITE): the base ("base") reads and writes
/// everything of the site; each wearer's body computer ("body-<wearer>") writes only its own up/
/// topics and reads only its own and the _all commands. (Pure.)
std::string MosquittoAcl(const std::string& site, const std::vector<std::string>& wearers);

/// What a field site needs to be secured, made in `dir` (I/O: openssl, mosquitto_passwd, files of
/// mode 0600): a CA and the broker's certificate for `broker_ip`, a credential per body computer
/// and the base's, the ACL, a mosquitto configuration (TLS listener on broker_ip:port, no
/// anonymous clients, bounds), and the site key for LCM authentication.
struct FieldCredentials {
  std::string dir, ca_cert, broker_conf, site_key;
  std::string base_user = "base", base_password_file;
  std::map<std::string, std::string> body_user, body_password_file, password;  // by wearer (password: by user)
};
FieldCredentials MakeFieldCredentials(const std::string& dir, const std::string& site, const std::vector<std::string>& wearers,
                                      const std::string& broker_ip, int port);

}  // namespace mocap::ops
