"""Radio parameters of a scenario: the base stations and the propagation / handover model."""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["BaseStation", "RadioConfig", "PATH_LOSS_MODELS", "NR_SUBCARRIER_SPACINGS_HZ",
           "NR_MAX_SPECTRAL_EFFICIENCY"]

#: Path-loss model names accepted in a scenario (3GPP TR 38.901 Table 7.4.1-1).
PATH_LOSS_MODELS = ("InF-SL", "InF-DL", "InF-SH", "InF-DH", "InH")

#: NR data-channel subcarrier spacings 15 * 2**mu kHz, mu = 0..3 (TS 38.211 Table 4.2-1) [Hz].
NR_SUBCARRIER_SPACINGS_HZ = (15e3, 30e3, 60e3, 120e3)

#: Spectral efficiency of the highest single-layer NR MCS, 256QAM at code rate 948/1024
#: (TS 38.214 Table 5.1.3.1-2, MCS 27) [bit/s/Hz].
NR_MAX_SPECTRAL_EFFICIENCY = 8 * 948 / 1024


@dataclass(frozen=True)
class BaseStation:
    """One gNB cell.

    Attributes:
        name: cell name (unique in a scenario).
        x, y: antenna position on the floor plan [m].
        height: antenna height above the floor [m].
        tx_power_dbm: total transmit power over the carrier [dBm].
        carrier_ghz: carrier frequency fc [GHz].
        bandwidth_mhz: channel bandwidth [MHz] (occupied 12 N_PRB SCS plus guard bands).
        n_prb: number of physical resource blocks (12 subcarriers each).
        antenna_gain_dbi: transmit antenna gain [dBi] (omnidirectional).
    """

    name: str
    x: float
    y: float
    height: float
    tx_power_dbm: float = 24.0
    carrier_ghz: float = 3.5
    bandwidth_mhz: float = 100.0
    n_prb: int = 273
    antenna_gain_dbi: float = 0.0

    @property
    def position(self) -> tuple[float, float, float]:
        return (self.x, self.y, self.height)

    @property
    def tx_power_per_re_dbm(self) -> float:
        """Transmit power per resource element [dBm]: P - 10 log10(12 N_RB)."""
        from math import log10

        return self.tx_power_dbm - 10.0 * log10(12 * self.n_prb)

    @property
    def subcarrier_spacing_hz(self) -> float:
        """Bandwidth of one resource element [Hz]: the largest NR subcarrier spacing whose
        12 N_RB subcarriers fit in the channel (273 PRB in 100 MHz: 30 kHz; 66 PRB in
        100 MHz: 120 kHz). The channel bandwidth / (12 N_RB) would count the guard bands
        (30.5 and 126 kHz). Raises ValueError when not even 15 kHz fits."""
        fit = self.bandwidth_mhz * 1e6 / (12 * self.n_prb) * (1 + 1e-9)
        fitting = [scs for scs in NR_SUBCARRIER_SPACINGS_HZ if scs <= fit]
        if not fitting:
            raise ValueError(f"cell {self.name!r}: {self.n_prb} PRB of 12 x 15 kHz exceed the "
                             f"{self.bandwidth_mhz} MHz channel")
        return fitting[-1]

    @property
    def occupied_bandwidth_mhz(self) -> float:
        """Bandwidth the data is sent on, 12 N_RB SCS [MHz] (98.28 MHz of a 100 MHz channel
        at 30 kHz): throughput scales with it, not with the channel bandwidth."""
        return 12 * self.n_prb * self.subcarrier_spacing_hz / 1e6


@dataclass(frozen=True)
class RadioConfig:
    """Propagation, shadowing and handover parameters shared by all cells.

    Attributes:
        model: path-loss scenario, one of ``PATH_LOSS_MODELS``.
        ue_height: receiver (robot antenna) height [m].
        ue_antenna_gain_dbi: receiver antenna gain [dBi].
        noise_figure_db: receiver noise figure [dB].
        penetration_loss_db: extra loss per obstacle the ray crosses [dB] (0: off).
        shadowing: draw spatially correlated log-normal shadow fading.
        decorrelation_m: override of the standard's shadowing decorrelation distance [m]
            (None: 10 m for InF; 10 m LOS / 6 m NLOS for InH).
        hysteresis_db: A3 hysteresis Hys [dB].
        a3_offset_db: A3 offset Off [dB].
        time_to_trigger_s: A3 time-to-trigger [s].
        measurement_noise_db: std of the RSRP measurement error [dB], for the soft
            handover-probability map.
        max_spectral_efficiency: cap of the truncated-Shannon throughput [bit/s/Hz]
            (default: single-layer NR 256QAM, `NR_MAX_SPECTRAL_EFFICIENCY`; TR 36.942's LTE
            value is 4.4).
    """

    model: str = "InF-DL"
    ue_height: float = 0.5
    ue_antenna_gain_dbi: float = 0.0
    noise_figure_db: float = 9.0
    penetration_loss_db: float = 0.0
    shadowing: bool = True
    decorrelation_m: float | None = None
    hysteresis_db: float = 3.0
    a3_offset_db: float = 0.0
    time_to_trigger_s: float = 0.256
    measurement_noise_db: float = 1.0
    max_spectral_efficiency: float = NR_MAX_SPECTRAL_EFFICIENCY
