"""One ns-3 802.11 channel shared by the ground station and every UAV.

Packets of their real size are injected at their send time from their
sender's current position; what ns-3 produces (delivery time, or nothing: a
loss) is the packet's fate. Node 0 is the ground station, node ``i`` UAV
``i``. Every node has a UDP socket; a packet carries its id in its first
eight bytes, so its delivery is matched to its send.

ns-3 is imported here only, lazily and once per process (``from ns import
ns`` parses the headers, 11-17 s): building a :class:`Ns3ChannelConfig`
never imports it, only :class:`Ns3Channel` does. ns-3 has one simulator per
process, so one channel is open at a time; :meth:`Ns3Channel.close` frees it.

Determinism: ns-3's RngRun comes from the seed and every random stream is
assigned explicitly (``AssignStreams``), so a seed gives the same delays in
any process and in any order of channels.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from netuav_common.errors import ConfigError
from netuav_common.validation import finite_float, nonneg_float

__all__ = [
    "FADING",
    "GROUND_ROLES",
    "PHY_MODES",
    "PROPAGATION",
    "RATE_CONTROLS",
    "Ns3Channel",
    "Ns3ChannelConfig",
    "Ns3Outcome",
    "ns3_config_from_parameters",
]

#: PHY modes each standard accepts with ``rate_control: constant``; the first is its default.
PHY_MODES: dict[str, tuple[str, ...]] = {
    "80211a": tuple(f"OfdmRate{r}Mbps" for r in (6, 9, 12, 18, 24, 36, 48, 54)),
    "80211g": tuple(f"ErpOfdmRate{r}Mbps" for r in (6, 9, 12, 18, 24, 36, 48, 54))
    + ("DsssRate1Mbps", "DsssRate2Mbps", "DsssRate5_5Mbps", "DsssRate11Mbps"),
    "80211b": ("DsssRate1Mbps", "DsssRate2Mbps", "DsssRate5_5Mbps", "DsssRate11Mbps"),
    "80211n": tuple(f"HtMcs{i}" for i in range(8)),
}
RATE_CONTROLS = ("ideal", "constant", "minstrel", "aarf")
PROPAGATION = ("log_distance", "friis", "range")
FADING = ("nakagami", "none")
GROUND_ROLES = ("adhoc", "ap")
_UDP_PORT = 9
_ID_BYTES = 8


@dataclass(frozen=True)
class Ns3ChannelConfig:
    """The 802.11 channel's parameters (flat scenario keys ``ns3.<name>``).

    Attributes
    ----------
    standard : {"80211g", "80211a", "80211b", "80211n"}
    rate_control : {"ideal", "constant", "minstrel", "aarf"}
        ``ideal`` picks the fastest mode the receiver's SNR allows; ``constant``
        sends data at ``data_mode`` and control frames (ACK) at ``control_mode``.
    data_mode, control_mode : str
        PHY modes for ``constant`` (default: the standard's lowest rate).
    propagation : {"log_distance", "friis", "range"}
        Path loss: log-distance with ``path_loss_exponent`` (reference loss
        46.68 dB at 1 m, ns-3's default), free space, or a hard ``max_range`` (m).
    fading : {"nakagami", "none"}
        Nakagami-m fading with ``nakagami_m`` (1 = Rayleigh) on top of the path loss.
    tx_power_dbm : float
        Every node's transmit power.
    ground_role : {"adhoc", "ap"}
        The ground station as an ad hoc peer, or as the access point the UAVs associate with.
    ground_position : (x, y, z)
        The ground station's antenna, world frame, m.
    lost_after : float
        A packet not delivered this long after its send time is counted lost, s.
    extra_bytes : int
        Bytes added to every packet's payload (e.g. DDS/RTPS headers); UDP, IP
        and MAC headers are ns-3's own.
    """

    standard: str = "80211g"
    rate_control: str = "ideal"
    data_mode: str = ""
    control_mode: str = ""
    propagation: str = "log_distance"
    path_loss_exponent: float = 3.0
    max_range: float = 100.0
    fading: str = "nakagami"
    nakagami_m: float = 1.0
    tx_power_dbm: float = 16.0
    ground_role: str = "adhoc"
    ground_position: tuple[float, float, float] = (0.0, 0.0, 0.0)
    lost_after: float = 1.0
    extra_bytes: int = 0

    def describe(self) -> dict[str, Any]:
        """JSON-able description, for reports and the relay's start-up line."""
        return {"type": "ns3", **{f.name: getattr(self, f.name) for f in _FIELDS}}


_FIELDS = Ns3ChannelConfig.__dataclass_fields__.values()


def _choice(value: Any, allowed: tuple[str, ...], name: str) -> str:
    if value not in allowed:
        raise ConfigError(f"{name} must be one of {list(allowed)}, got {value!r}")
    return str(value)


def ns3_config_from_parameters(params: Mapping[str, Any], where: str = "ns3") -> Ns3ChannelConfig:
    """Validate the channel's flat parameters (names without the ``ns3.`` prefix).

    Raises
    ------
    ConfigError
        For an unknown name or an invalid value, naming ``<where>.<name>``.
    """
    names = {f.name for f in _FIELDS}
    unknown = sorted(set(params) - names)
    if unknown:
        raise ConfigError(f"unknown parameter(s) {[f'{where}.{k}' for k in unknown]}; allowed: "
                         + ", ".join(f"{where}.{n}" for n in sorted(names)))
    p = dict(params)
    default = Ns3ChannelConfig()
    standard = _choice(p.get("standard", default.standard), tuple(PHY_MODES), f"{where}.standard")
    modes = PHY_MODES[standard]
    data_mode = _choice(p.get("data_mode") or modes[0], modes, f"{where}.data_mode")
    control_mode = _choice(p.get("control_mode") or modes[0], modes, f"{where}.control_mode")
    position = p.get("ground_position", list(default.ground_position))
    if not isinstance(position, (list, tuple)) or len(position) != 3:
        raise ConfigError(f"{where}.ground_position must be [x, y, z] in m, got {position!r}")
    extra = p.get("extra_bytes", default.extra_bytes)
    if isinstance(extra, bool) or not isinstance(extra, int) or not 0 <= extra <= 60000:
        raise ConfigError(f"{where}.extra_bytes must be an integer in 0..60000, got {extra!r}")
    exponent = finite_float(p.get("path_loss_exponent", default.path_loss_exponent), f"{where}.path_loss_exponent")
    if exponent <= 0.0:
        raise ConfigError(f"{where}.path_loss_exponent must be > 0, got {exponent}")
    max_range = finite_float(p.get("max_range", default.max_range), f"{where}.max_range")
    nakagami_m = finite_float(p.get("nakagami_m", default.nakagami_m), f"{where}.nakagami_m")
    lost_after = finite_float(p.get("lost_after", default.lost_after), f"{where}.lost_after")
    for name, value in (("max_range", max_range), ("nakagami_m", nakagami_m), ("lost_after", lost_after)):
        if value <= 0.0:
            raise ConfigError(f"{where}.{name} must be > 0, got {value}")
    return Ns3ChannelConfig(
        standard=standard,
        rate_control=_choice(p.get("rate_control", default.rate_control), RATE_CONTROLS, f"{where}.rate_control"),
        data_mode=data_mode,
        control_mode=control_mode,
        propagation=_choice(p.get("propagation", default.propagation), PROPAGATION, f"{where}.propagation"),
        path_loss_exponent=exponent,
        max_range=max_range,
        fading=_choice(p.get("fading", default.fading), FADING, f"{where}.fading"),
        nakagami_m=nakagami_m,
        tx_power_dbm=finite_float(p.get("tx_power_dbm", default.tx_power_dbm), f"{where}.tx_power_dbm"),
        ground_role=_choice(p.get("ground_role", default.ground_role), GROUND_ROLES, f"{where}.ground_role"),
        ground_position=tuple(finite_float(v, f"{where}.ground_position[{i}]")  # type: ignore[arg-type]
                              for i, v in enumerate(position)),
        lost_after=lost_after,
        extra_bytes=int(extra),
    )


@dataclass(frozen=True)
class Ns3Outcome:
    """Fate of one injected packet: delivered after ``delay_s``, or lost."""

    packet_id: int
    send_time_s: float
    delay_s: float  # NaN when lost
    lost: bool


# ---------------------------------------------------------------------------
# The ns-3 side: one C++ class, compiled by cppyy once per process.
# ---------------------------------------------------------------------------

_CPP = r"""
#include <cstring>
#include <string>
#include <vector>
namespace netuav_ns3 {
using namespace ns3;
struct Delivery { uint64_t id; double time; };
class Fleet {
 public:
  Fleet(uint32_t n, std::string standard, std::string manager, std::string dataMode, std::string controlMode,
        std::string propagation, double exponent, double maxRange, double nakagamiM, double txPowerDbm,
        bool groundIsAp, uint64_t rngRun, uint16_t port) : m_port(port) {
    RngSeedManager::SetSeed(1);
    RngSeedManager::SetRun(rngRun);
    m_nodes.Create(n);
    YansWifiChannelHelper ch;
    ch.SetPropagationDelay("ns3::ConstantSpeedPropagationDelayModel");
    if (propagation == "friis") ch.AddPropagationLoss("ns3::FriisPropagationLossModel");
    else if (propagation == "range")
      ch.AddPropagationLoss("ns3::RangePropagationLossModel", "MaxRange", DoubleValue(maxRange));
    else ch.AddPropagationLoss("ns3::LogDistancePropagationLossModel", "Exponent", DoubleValue(exponent));
    if (nakagamiM > 0)
      ch.AddPropagationLoss("ns3::NakagamiPropagationLossModel", "m0", DoubleValue(nakagamiM),
                            "m1", DoubleValue(nakagamiM), "m2", DoubleValue(nakagamiM));
    Ptr<YansWifiChannel> channel = ch.Create();
    YansWifiPhyHelper phy;
    phy.SetChannel(channel);
    phy.Set("TxPowerStart", DoubleValue(txPowerDbm));
    phy.Set("TxPowerEnd", DoubleValue(txPowerDbm));
    WifiHelper wifi;
    if (standard == "80211a") wifi.SetStandard(WIFI_STANDARD_80211a);
    else if (standard == "80211b") wifi.SetStandard(WIFI_STANDARD_80211b);
    else if (standard == "80211n") wifi.SetStandard(WIFI_STANDARD_80211n);
    else wifi.SetStandard(WIFI_STANDARD_80211g);
    if (manager == "constant")
      wifi.SetRemoteStationManager("ns3::ConstantRateWifiManager", "DataMode", StringValue(dataMode),
                                   "ControlMode", StringValue(controlMode));
    else if (manager == "minstrel")
      wifi.SetRemoteStationManager(standard == "80211n" ? "ns3::MinstrelHtWifiManager" : "ns3::MinstrelWifiManager");
    else if (manager == "aarf") wifi.SetRemoteStationManager("ns3::AarfWifiManager");
    else wifi.SetRemoteStationManager("ns3::IdealWifiManager");
    WifiMacHelper mac;
    NetDeviceContainer devices;
    if (groundIsAp) {
      Ssid ssid("netuav");
      mac.SetType("ns3::ApWifiMac", "Ssid", SsidValue(ssid));
      devices.Add(wifi.Install(phy, mac, m_nodes.Get(0)));
      mac.SetType("ns3::StaWifiMac", "Ssid", SsidValue(ssid), "ActiveProbing", BooleanValue(false));
      for (uint32_t i = 1; i < n; ++i) devices.Add(wifi.Install(phy, mac, m_nodes.Get(i)));
    } else {
      mac.SetType("ns3::AdhocWifiMac");
      devices = wifi.Install(phy, mac, m_nodes);
    }
    int64_t stream = 1;
    stream += wifi.AssignStreams(devices, stream);
    ch.AssignStreams(channel, stream);
    MobilityHelper mobility;
    mobility.SetMobilityModel("ns3::ConstantPositionMobilityModel");
    mobility.Install(m_nodes);
    InternetStackHelper internet;
    internet.Install(m_nodes);
    Ipv4AddressHelper ipv4;
    ipv4.SetBase("10.1.0.0", "255.255.0.0");
    Ipv4InterfaceContainer ifaces = ipv4.Assign(devices);
    NeighborCacheHelper neighbours;  // no ARP exchange before the first packet
    neighbours.PopulateNeighborCache();
    for (uint32_t i = 0; i < n; ++i) {
      m_addresses.push_back(ifaces.GetAddress(i));
      Ptr<Socket> s = Socket::CreateSocket(m_nodes.Get(i), UdpSocketFactory::GetTypeId());
      s->Bind(InetSocketAddress(Ipv4Address::GetAny(), m_port));
      s->SetRecvCallback(MakeCallback(&Fleet::Receive, this));
      m_sockets.push_back(s);
    }
  }
  void SetPosition(uint32_t i, double x, double y, double z) {
    m_nodes.Get(i)->GetObject<MobilityModel>()->SetPosition(Vector(x, y, z));
  }
  void Send(uint64_t id, uint32_t src, uint32_t dst, uint32_t size, double at) {
    Time delay = Seconds(at) - Simulator::Now();
    if (delay.IsNegative()) delay = Seconds(0);
    Simulator::ScheduleWithContext(m_nodes.Get(src)->GetId(), delay, &Fleet::DoSend, this, id, src, dst, size);
  }
  void RunUntil(double t) {
    Time stop = Seconds(t) - Simulator::Now();
    if (stop.IsStrictlyPositive()) { Simulator::Stop(stop); Simulator::Run(); }
  }
  double Now() const { return Simulator::Now().GetSeconds(); }
  std::vector<Delivery> Take() { std::vector<Delivery> out; out.swap(m_deliveries); return out; }
  void Close() {
    for (auto& s : m_sockets) s->Close();
    m_sockets.clear();
    Simulator::Destroy();
  }
 private:
  void DoSend(uint64_t id, uint32_t src, uint32_t dst, uint32_t size) {
    std::vector<uint8_t> buf(size < 8 ? 8 : size, 0);
    std::memcpy(buf.data(), &id, 8);
    m_sockets[src]->SendTo(Create<Packet>(buf.data(), buf.size()), 0, InetSocketAddress(m_addresses[dst], m_port));
  }
  void Receive(Ptr<Socket> socket) {
    Ptr<Packet> p;
    while ((p = socket->Recv())) {
      uint64_t id = 0;
      p->CopyData(reinterpret_cast<uint8_t*>(&id), 8);
      m_deliveries.push_back({id, Simulator::Now().GetSeconds()});
    }
  }
  uint16_t m_port;
  NodeContainer m_nodes;
  std::vector<Ptr<Socket>> m_sockets;
  std::vector<Ipv4Address> m_addresses;
  std::vector<Delivery> m_deliveries;
};
}
"""

_load_lock = threading.Lock()
_fleet_class: Any = None
_open = threading.Lock()  # held while a channel is open: ns-3 has one simulator per process


def _fleet() -> Any:
    """The compiled C++ class; imports ns-3 on first use (once per process)."""
    global _fleet_class
    with _load_lock:
        if _fleet_class is None:
            import cppyy
            from ns import ns  # noqa: F401  (loads the ns-3 libraries and headers into cppyy)

            cppyy.cppdef(_CPP)
            _fleet_class = cppyy.gbl.netuav_ns3.Fleet
        return _fleet_class


def rng_run(seed: int) -> int:
    """ns-3's RngRun for a scenario seed (ns-3 runs are numbered from 1)."""
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ValueError(f"seed must be a non-negative integer, got {seed!r}")
    return seed + 1


@dataclass
class _Pending:
    send_time_s: float
    lost_at_s: float


@dataclass
class Ns3Channel:
    """An open ns-3 channel for ``n_uav`` UAVs and the ground station.

    Parameters
    ----------
    config : Ns3ChannelConfig
    n_uav : int
    seed : int
        Gives ns-3's RngRun (:func:`rng_run`).

    Time starts at 0 and only moves forward (:meth:`advance`). Close the
    channel (or use it as a context manager) before opening another.
    """

    config: Ns3ChannelConfig
    n_uav: int
    seed: int
    _fleet: Any = field(init=False, repr=False)
    _pending: dict[int, _Pending] = field(init=False, default_factory=dict, repr=False)
    _next_id: int = field(init=False, default=0)
    _now: float = field(init=False, default=0.0)

    def __post_init__(self) -> None:
        if isinstance(self.n_uav, bool) or not isinstance(self.n_uav, int) or self.n_uav < 1:
            raise ValueError(f"n_uav must be an integer >= 1, got {self.n_uav!r}")
        run = rng_run(self.seed)
        fleet = _fleet()
        if not _open.acquire(blocking=False):
            raise RuntimeError("another Ns3Channel is open in this process; close it first")
        c = self.config
        try:
            self._fleet = fleet(self.n_uav + 1, c.standard, c.rate_control, c.data_mode, c.control_mode,
                                c.propagation, c.path_loss_exponent, c.max_range,
                                c.nakagami_m if c.fading == "nakagami" else 0.0, c.tx_power_dbm,
                                c.ground_role == "ap", run, _UDP_PORT)
        except Exception:
            _open.release()
            raise
        self.set_position(0, c.ground_position)

    @property
    def now_s(self) -> float:
        """ns-3's clock, s."""
        return self._now

    @property
    def pending(self) -> int:
        """Packets injected whose fate is not known yet."""
        return len(self._pending)

    def set_position(self, node: int, xyz: Any) -> None:
        """Move node ``node`` (0 = ground, i = UAV i) to ``xyz`` (world frame, m), from now on."""
        if not 0 <= node <= self.n_uav:
            raise ValueError(f"node must be in 0..{self.n_uav}, got {node}")
        x, y, z = (float(v) for v in xyz)
        if not all(math.isfinite(v) for v in (x, y, z)):
            raise ValueError(f"position of node {node} must be finite, got {xyz!r}")
        self._fleet.SetPosition(node, x, y, z)

    def send(self, send_time_s: float, src: int, dst: int, size_bytes: int) -> int:
        """Inject a packet of ``size_bytes`` (payload) from node ``src`` to ``dst``; returns its id.

        ``send_time_s`` earlier than :attr:`now_s` (ns-3 already past it) is
        sent at :attr:`now_s`; the delay is still counted from ``send_time_s``.
        """
        t = nonneg_float(send_time_s, "send_time_s")
        if src == dst or not (0 <= src <= self.n_uav and 0 <= dst <= self.n_uav):
            raise ValueError(f"src and dst must be different nodes in 0..{self.n_uav}, got {src}, {dst}")
        size = max(int(size_bytes), 0) + self.config.extra_bytes
        pid = self._next_id
        self._next_id += 1
        self._pending[pid] = _Pending(t, t + self.config.lost_after)
        self._fleet.Send(pid, src, dst, max(size, _ID_BYTES), max(t, self._now))
        return pid

    def advance(self, t: float) -> list[Ns3Outcome]:
        """Run ns-3 up to ``t`` s; the packets delivered by then, and those counted lost.

        Deliveries come in delivery order, then the losses in id order.
        """
        t = finite_float(t, "t")
        if t > self._now:
            self._fleet.RunUntil(t)
            self._now = t
        out: list[Ns3Outcome] = []
        for d in self._fleet.Take():
            pending = self._pending.pop(int(d.id), None)
            if pending is not None:  # a duplicate (MAC retry after a lost ACK) is delivered once
                out.append(Ns3Outcome(int(d.id), pending.send_time_s, float(d.time) - pending.send_time_s, False))
        lost = [pid for pid, p in self._pending.items() if p.lost_at_s <= self._now]
        for pid in lost:
            p = self._pending.pop(pid)
            out.append(Ns3Outcome(pid, p.send_time_s, math.nan, True))
        return out

    def close(self) -> None:
        """Destroy the ns-3 simulation, so another channel can open."""
        if getattr(self, "_fleet", None) is not None:
            self._fleet.Close()
            self._fleet = None
            _open.release()

    def __enter__(self) -> Ns3Channel:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
