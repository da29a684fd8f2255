/* Generated from the bus-schema field tables by `cargo test -p bus-schema --test bindings` (BLESS=1 rewrites it). Do not edit. */
#ifndef GHV_BUS_H
#define GHV_BUS_H

#include <stdint.h>

#define GHV_SCHEMA_VERSION 2
#define GHV_EVENT_SAMPLE 1
#define GHV_EVENT_PUBLISHER_DROPPED 2
#define GHV_EVENT_PUBLISHER_DEAD 3
#define GHV_EVENT_ID_MAX 7

/* Plant truth state: the 13 integrated states plus derived air data, propulsion and mass properties, and the inputs actually applied in this tick. */
#define GHV_PLANTSTATE_TYPE_NAME "ghv.PlantState.v2.95b1c34537f09ac4"
#define GHV_PLANTSTATE_SIZE 264
#define GHV_PLANTSTATE_TOPIC "plant_state"
typedef struct ghv_PlantState {
#ifdef __cplusplus
    static constexpr const char* IOX2_TYPE_NAME = "ghv.PlantState.v2.95b1c34537f09ac4";
#endif
    uint64_t seq; /* - @ 0 */
    uint64_t sim_time_ns; /* ns @ 8 */
    uint64_t mono_ns; /* ns @ 16 */
    double north_ft; /* ft @ 24 */
    double east_ft; /* ft @ 32 */
    double alt_ft; /* ft @ 40 */
    double u_fps; /* ft/s @ 48 */
    double v_fps; /* ft/s @ 56 */
    double w_fps; /* ft/s @ 64 */
    double phi_rad; /* rad @ 72 */
    double theta_rad; /* rad @ 80 */
    double psi_rad; /* rad @ 88 */
    double p_radps; /* rad/s @ 96 */
    double q_radps; /* rad/s @ 104 */
    double r_radps; /* rad/s @ 112 */
    double weight_lb; /* lb @ 120 */
    double mach; /* - @ 128 */
    double alpha_rad; /* rad @ 136 */
    double beta_rad; /* rad @ 144 */
    double gamma_rad; /* rad @ 152 */
    double qbar_psf; /* lbf/ft^2 @ 160 */
    double vt_fps; /* ft/s @ 168 */
    double thrust_lbf; /* lbf @ 176 */
    double fuel_flow_lbps; /* lb/s @ 184 */
    double x_cg_ft; /* ft @ 192 */
    double ixx_slug_ft2; /* slug*ft^2 @ 200 */
    double iyy_slug_ft2; /* slug*ft^2 @ 208 */
    double izz_slug_ft2; /* slug*ft^2 @ 216 */
    double ixz_slug_ft2; /* slug*ft^2 @ 224 */
    double applied_aileron_deg; /* deg @ 232 */
    double applied_elevator_deg; /* deg @ 240 */
    double applied_rudder_deg; /* deg @ 248 */
    double applied_equivalence_ratio; /* - @ 256 */
} ghv_PlantState;

/* What a controller may use: the plant states and air data as sensed, with optional noise and disturbance from the run config (`flags` says which were applied). */
#define GHV_MEASUREMENT_TYPE_NAME "ghv.Measurement.v2.dd825f8726b3b131"
#define GHV_MEASUREMENT_SIZE 232
#define GHV_MEASUREMENT_TOPIC "measurement"
typedef struct ghv_Measurement {
#ifdef __cplusplus
    static constexpr const char* IOX2_TYPE_NAME = "ghv.Measurement.v2.dd825f8726b3b131";
#endif
    uint64_t seq; /* - @ 0 */
    uint64_t sim_time_ns; /* ns @ 8 */
    uint64_t mono_ns; /* ns @ 16 */
    uint64_t source_seq; /* - @ 24 */
    uint64_t flags; /* - @ 32 */
    double north_ft; /* ft @ 40 */
    double east_ft; /* ft @ 48 */
    double alt_ft; /* ft @ 56 */
    double u_fps; /* ft/s @ 64 */
    double v_fps; /* ft/s @ 72 */
    double w_fps; /* ft/s @ 80 */
    double phi_rad; /* rad @ 88 */
    double theta_rad; /* rad @ 96 */
    double psi_rad; /* rad @ 104 */
    double p_radps; /* rad/s @ 112 */
    double q_radps; /* rad/s @ 120 */
    double r_radps; /* rad/s @ 128 */
    double weight_lb; /* lb @ 136 */
    double mach; /* - @ 144 */
    double alpha_rad; /* rad @ 152 */
    double beta_rad; /* rad @ 160 */
    double gamma_rad; /* rad @ 168 */
    double qbar_psf; /* lbf/ft^2 @ 176 */
    double vt_fps; /* ft/s @ 184 */
    double applied_aileron_deg; /* deg @ 192 */
    double applied_elevator_deg; /* deg @ 200 */
    double applied_rudder_deg; /* deg @ 208 */
    double applied_equivalence_ratio; /* - @ 216 */
    uint64_t active_slot; /* - @ 224 */
} ghv_Measurement;

/* Guidance commands to the outer loop: Mach, altitude, sideslip and heading. */
#define GHV_GUIDANCECOMMAND_TYPE_NAME "ghv.GuidanceCommand.v2.d1a0bd065b1894d1"
#define GHV_GUIDANCECOMMAND_SIZE 56
#define GHV_GUIDANCECOMMAND_TOPIC "guidance_cmd"
typedef struct ghv_GuidanceCommand {
#ifdef __cplusplus
    static constexpr const char* IOX2_TYPE_NAME = "ghv.GuidanceCommand.v2.d1a0bd065b1894d1";
#endif
    uint64_t seq; /* - @ 0 */
    uint64_t sim_time_ns; /* ns @ 8 */
    uint64_t mono_ns; /* ns @ 16 */
    double mach_cmd; /* - @ 24 */
    double alt_cmd_ft; /* ft @ 32 */
    double beta_cmd_rad; /* rad @ 40 */
    double heading_cmd_rad; /* rad @ 48 */
} ghv_GuidanceCommand;

/* Inner-loop references produced by the outer loop: bank, pitch, sideslip and Mach. */
#define GHV_INNERLOOPREF_TYPE_NAME "ghv.InnerLoopRef.v2.cec1720efc6b0a09"
#define GHV_INNERLOOPREF_SIZE 64
#define GHV_INNERLOOPREF_TOPIC "inner_ref"
typedef struct ghv_InnerLoopRef {
#ifdef __cplusplus
    static constexpr const char* IOX2_TYPE_NAME = "ghv.InnerLoopRef.v2.cec1720efc6b0a09";
#endif
    uint64_t seq; /* - @ 0 */
    uint64_t sim_time_ns; /* ns @ 8 */
    uint64_t mono_ns; /* ns @ 16 */
    uint64_t source_seq; /* - @ 24 */
    double phi_ref_rad; /* rad @ 32 */
    double theta_ref_rad; /* rad @ 40 */
    double beta_ref_rad; /* rad @ 48 */
    double mach_ref; /* - @ 56 */
} ghv_InnerLoopRef;

/* Surface and throttle commands to the plant, with the mixed elevons (`left = aileron + elevator`, `right = -aileron + elevator`). */
#define GHV_SURFACECOMMAND_TYPE_NAME "ghv.SurfaceCommand.v2.964ced85b5265662"
#define GHV_SURFACECOMMAND_SIZE 80
#define GHV_SURFACECOMMAND_TOPIC "surface_cmd"
typedef struct ghv_SurfaceCommand {
#ifdef __cplusplus
    static constexpr const char* IOX2_TYPE_NAME = "ghv.SurfaceCommand.v2.964ced85b5265662";
#endif
    uint64_t seq; /* - @ 0 */
    uint64_t sim_time_ns; /* ns @ 8 */
    uint64_t mono_ns; /* ns @ 16 */
    uint64_t plant_seq; /* - @ 24 */
    double aileron_deg; /* deg @ 32 */
    double elevator_deg; /* deg @ 40 */
    double rudder_deg; /* deg @ 48 */
    double equivalence_ratio; /* - @ 56 */
    double left_elevon_deg; /* deg @ 64 */
    double right_elevon_deg; /* deg @ 72 */
} ghv_SurfaceCommand;

/* Controller status: the scheduling point in use, saturation flags and health. */
#define GHV_CONTROLLERSTATUS_TYPE_NAME "ghv.ControllerStatus.v2.8e719b68c4b85cf8"
#define GHV_CONTROLLERSTATUS_SIZE 112
#define GHV_CONTROLLERSTATUS_TOPIC "controller_status"
typedef struct ghv_ControllerStatus {
#ifdef __cplusplus
    static constexpr const char* IOX2_TYPE_NAME = "ghv.ControllerStatus.v2.8e719b68c4b85cf8";
#endif
    uint64_t seq; /* - @ 0 */
    uint64_t sim_time_ns; /* ns @ 8 */
    uint64_t mono_ns; /* ns @ 16 */
    uint64_t plant_seq; /* - @ 24 */
    double sched_mach; /* - @ 32 */
    double sched_weight_lb; /* lb @ 40 */
    double sched_alt_ft; /* ft @ 48 */
    uint64_t sched_index; /* - @ 56 */
    uint64_t saturation_flags; /* - @ 64 */
    uint64_t health; /* - @ 72 */
    uint64_t loop_time_ns; /* ns @ 80 */
    uint64_t deadline_misses; /* - @ 88 */
    uint64_t sched_clamped; /* - @ 96 */
    double nearest_gamma; /* - @ 104 */
} ghv_ControllerStatus;

/* Which controller flies and why: published by the plant every tick of a flight with a standby (`[backup_controller]`), after it decided the tick's command. */
#define GHV_ARBITRATION_TYPE_NAME "ghv.Arbitration.v2.e890ecb02e02d86b"
#define GHV_ARBITRATION_SIZE 96
#define GHV_ARBITRATION_TOPIC "arbitration"
typedef struct ghv_Arbitration {
#ifdef __cplusplus
    static constexpr const char* IOX2_TYPE_NAME = "ghv.Arbitration.v2.e890ecb02e02d86b";
#endif
    uint64_t seq; /* - @ 0 */
    uint64_t sim_time_ns; /* ns @ 8 */
    uint64_t mono_ns; /* ns @ 16 */
    uint64_t active_slot; /* - @ 24 */
    uint64_t reason; /* - @ 32 */
    uint64_t switches; /* - @ 40 */
    uint64_t primary_state; /* - @ 48 */
    uint64_t backup_state; /* - @ 56 */
    uint64_t last_switch_seq; /* - @ 64 */
    double last_elevator_jump_deg; /* deg @ 72 */
    uint64_t request_id; /* - @ 80 */
    uint64_t request_result; /* - @ 88 */
} ghv_Arbitration;

/* An operator's request to switch controllers (`ghv ctl switch`). */
#define GHV_SWITCHREQUEST_TYPE_NAME "ghv.SwitchRequest.v2.05823578d5144dc6"
#define GHV_SWITCHREQUEST_SIZE 40
#define GHV_SWITCHREQUEST_TOPIC "switch_request"
typedef struct ghv_SwitchRequest {
#ifdef __cplusplus
    static constexpr const char* IOX2_TYPE_NAME = "ghv.SwitchRequest.v2.05823578d5144dc6";
#endif
    uint64_t seq; /* - @ 0 */
    uint64_t sim_time_ns; /* ns @ 8 */
    uint64_t mono_ns; /* ns @ 16 */
    uint64_t request_id; /* - @ 24 */
    uint64_t target_slot; /* - @ 32 */
} ghv_SwitchRequest;

/* Liveness beacon every process sends at `HEARTBEAT_RATE_HZ`. */
#define GHV_HEARTBEAT_TYPE_NAME "ghv.Heartbeat.v2.78ab742f4cb18a75"
#define GHV_HEARTBEAT_SIZE 56
#define GHV_HEARTBEAT_TOPIC "heartbeat"
typedef struct ghv_Heartbeat {
#ifdef __cplusplus
    static constexpr const char* IOX2_TYPE_NAME = "ghv.Heartbeat.v2.78ab742f4cb18a75";
#endif
    uint64_t seq; /* - @ 0 */
    uint64_t sim_time_ns; /* ns @ 8 */
    uint64_t mono_ns; /* ns @ 16 */
    uint64_t role; /* - @ 24 */
    uint64_t pid; /* - @ 32 */
    uint64_t state; /* - @ 40 */
    uint64_t schema_version; /* - @ 48 */
} ghv_Heartbeat;

/* A fault raised by any process, with a short NUL-padded ASCII description. */
#define GHV_FAULT_TYPE_NAME "ghv.Fault.v2.83f9040d64545283"
#define GHV_FAULT_SIZE 216
#define GHV_FAULT_TOPIC "fault"
typedef struct ghv_Fault {
#ifdef __cplusplus
    static constexpr const char* IOX2_TYPE_NAME = "ghv.Fault.v2.83f9040d64545283";
#endif
    uint64_t seq; /* - @ 0 */
    uint64_t sim_time_ns; /* ns @ 8 */
    uint64_t mono_ns; /* ns @ 16 */
    uint64_t role; /* - @ 24 */
    uint64_t pid; /* - @ 32 */
    uint64_t code; /* - @ 40 */
    uint64_t severity; /* - @ 48 */
    uint8_t text[160]; /* - @ 56 */
} ghv_Fault;

/* One line of a process's log output (levels as foxglove.Log: 1 debug .. 5 fatal). */
#define GHV_LOGLINE_TYPE_NAME "ghv.LogLine.v2.edbef21a48ba5164"
#define GHV_LOGLINE_SIZE 200
#define GHV_LOGLINE_TOPIC "log"
typedef struct ghv_LogLine {
#ifdef __cplusplus
    static constexpr const char* IOX2_TYPE_NAME = "ghv.LogLine.v2.edbef21a48ba5164";
#endif
    uint64_t seq; /* - @ 0 */
    uint64_t sim_time_ns; /* ns @ 8 */
    uint64_t mono_ns; /* ns @ 16 */
    uint64_t role; /* - @ 24 */
    uint64_t level; /* - @ 32 */
    uint8_t text[160]; /* - @ 40 */
} ghv_LogLine;

/* The recorder's progress: everything up to `recorded_plant_seq` is in the log. */
#define GHV_RECORDERPROGRESS_TYPE_NAME "ghv.RecorderProgress.v2.d210c3350c8e5222"
#define GHV_RECORDERPROGRESS_SIZE 40
#define GHV_RECORDERPROGRESS_TOPIC "recorder_progress"
typedef struct ghv_RecorderProgress {
#ifdef __cplusplus
    static constexpr const char* IOX2_TYPE_NAME = "ghv.RecorderProgress.v2.d210c3350c8e5222";
#endif
    uint64_t seq; /* - @ 0 */
    uint64_t sim_time_ns; /* ns @ 8 */
    uint64_t mono_ns; /* ns @ 16 */
    uint64_t recorded_plant_seq; /* - @ 24 */
    uint64_t missed; /* - @ 32 */
} ghv_RecorderProgress;

#define GHV_FAULT_CODE_CONTROLLER_LOST 1ULL
#define GHV_FAULT_CODE_GUIDANCE_LOST 2ULL
#define GHV_FAULT_CODE_RECORDER_LOST 3ULL
#define GHV_FAULT_CODE_CONTROLLER_RECOVERED 4ULL
#define GHV_FAULT_CODE_GUIDANCE_RECOVERED 5ULL
#define GHV_FAULT_CODE_CONTROLLER_SWITCHED 6ULL
#define GHV_FAULT_CODE_SWITCH_REFUSED 7ULL
#define GHV_FAULT_CODE_CONTROLLER_REJOINED 8ULL
#define GHV_FAULT_CODE_PLANT_DIED 9ULL
#define GHV_FAULT_CODE_RECORDER_DIED 10ULL
#define GHV_ROLE_PLANT 1ULL
#define GHV_ROLE_CONTROLLER 2ULL
#define GHV_ROLE_GUIDANCE 3ULL
#define GHV_ROLE_RECORDER 4ULL
#define GHV_ROLE_SUPERVISOR 5ULL
#define GHV_ROLE_CONTROLLER_BACKUP 6ULL
#define GHV_MEAS_FLAGS_NOISE 1ULL
#define GHV_MEAS_FLAGS_DISTURBANCE 2ULL
#define GHV_SAT_AILERON 1ULL
#define GHV_SAT_ELEVATOR 2ULL
#define GHV_SAT_RUDDER 4ULL
#define GHV_SAT_EQUIVALENCE_RATIO 8ULL
#define GHV_SAT_LEFT_ELEVON 16ULL
#define GHV_SAT_RIGHT_ELEVON 32ULL
#define GHV_HEALTH_OK 0ULL
#define GHV_HEALTH_DEGRADED 1ULL
#define GHV_HEALTH_FAILED 2ULL
#define GHV_HB_STATE_STARTING 0ULL
#define GHV_HB_STATE_RUNNING 1ULL
#define GHV_HB_STATE_STOPPING 2ULL
#define GHV_SEVERITY_INFO 0ULL
#define GHV_SEVERITY_WARNING 1ULL
#define GHV_SEVERITY_ERROR 2ULL
#define GHV_SEVERITY_FATAL 3ULL
#define GHV_ARBITRATION_PRIMARY 0ULL
#define GHV_ARBITRATION_BACKUP 1ULL
#define GHV_ARBITRATION_NONE 2ULL
#define GHV_ARBITRATION_REASON_START 0ULL
#define GHV_ARBITRATION_REASON_LOST 1ULL
#define GHV_ARBITRATION_REASON_FAILED 2ULL
#define GHV_ARBITRATION_REASON_CLAMPED 3ULL
#define GHV_ARBITRATION_REASON_SATURATED 4ULL
#define GHV_ARBITRATION_REASON_SCHEDULED 5ULL
#define GHV_ARBITRATION_REASON_OPERATOR 6ULL
#define GHV_ARBITRATION_STATE_OK 0ULL
#define GHV_ARBITRATION_STATE_DEGRADED 1ULL
#define GHV_ARBITRATION_STATE_LOST 2ULL
#define GHV_ARBITRATION_STATE_ABSENT 3ULL
#define GHV_ARBITRATION_RESULT_NONE 0ULL
#define GHV_ARBITRATION_RESULT_DONE 1ULL
#define GHV_ARBITRATION_RESULT_REFUSED 2ULL
#define GHV_ARBITRATION_RESULT_ALREADY_ACTIVE 3ULL

#endif /* GHV_BUS_H */
