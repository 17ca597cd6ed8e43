"""Fault injection, set per run. Off by default, apart from the realistic noise the sensor models
always have. A spec string such as `sonar_dropout=0.2,kidnap_at_s=120` sets them from the command line."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field, ValidationError

from ..engine.errors import UserError, did_you_mean


class Faults(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    sonar_dropout: float = Field(0.0, ge=0, le=1, description="extra chance that a sonar reading is lost")
    encoder_slip: float = Field(0.0, ge=0, le=1, description="standard deviation of wheel slip, as a fraction")
    camera_drop: float = Field(0.0, ge=0, le=1, description="chance that a camera frame is dropped")
    grasp_failure: float = Field(0.0, ge=0, le=1, description="chance that a good grasp still fails")
    kidnap_at_s: float | None = Field(None, ge=0, description="teleport the robot to a random free pose then")
    lighting: float = Field(0.15, ge=0, le=1, description="frame-to-frame brightness variation (realistic noise)")

    @classmethod
    def parse(cls, spec: str | None) -> Faults:
        """Faults from `name=value,name=value` (an empty spec: none)."""
        if not spec:
            return cls()
        values: dict[str, object] = {}
        for part in spec.split(","):
            name, sep, value = part.partition("=")
            name = name.strip()
            if not sep or name not in cls.model_fields:
                hint = did_you_mean(name, cls.model_fields) or f"faults: {', '.join(cls.model_fields)}"
                raise UserError.single("--faults", "bad-faults", f"bad fault '{part.strip()}'", hint)
            values[name] = value.strip()
        try:
            return cls.model_validate(values)
        except ValidationError as exc:
            first = exc.errors()[0]
            raise UserError.single("--faults", "bad-faults", f"{first['loc'][0]}: {first['msg']}") from None
