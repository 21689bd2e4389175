; p3d robot parameter file for the Pioneer 3-AT with SH (ARCOS) controller ("p3at-sh").
; Written for p3d in ARIA's .p format; values are the manufacturer's published figures
; (see protocol.md §5). Keywords are case-insensitive; text after ';' is a comment.
ConfigVersion 2.0

Section General settings
Class Pioneer
Subclass p3at-sh
RobotRadius 500
RobotDiagonal 120
RobotWidth 505
RobotLength 626
RobotLengthFront 313
RobotLengthRear 313
Holonomic true
MaxRVelocity 300
MaxVelocity 1200
MaxLatVelocity 0
HasMoveCommand true
RequestIOPackets false
RequestEncoderPackets false
SwitchToBaudRate 38400

Section Conversion factors
AngleConvFactor 0.00153   ; rad per 1/4096 turn, as ARIA's files round it
DistConvFactor 1.0
VelConvFactor 1.0
RangeConvFactor 1.0
DiffConvFactor 0.0034
Vel2Divisor 20
GyroScaler 1.626

Section Accessories the robot has
TableSensingIR false
NewTableSensingIR false
FrontBumpers false        ; ARIA's default; CONFIG FRONTBUMPS overrides it in p3d
NumFrontBumpers 5
RearBumpers false
NumRearBumpers 5

Section IR parameters
IRNum 0

Section Movement control parameters
; 0 = use the values the firmware reports in CONFIG
SettableVelMaxes true
TransVelMax 0
RotVelMax 0
SettableAccsDecs true
TransAccel 0
TransDecel 0
RotAccel 0
RotDecel 0
HasLatVel false
LatVelMax 0
LatAccel 0
LatDecel 0

Section Compass parameters
CompassType robot

Section Sonar parameters
SonarNum 16
; SonarUnit <number> <x mm> <y mm> <heading deg>
SonarUnit 0 147 136 90
SonarUnit 1 193 119 50
SonarUnit 2 227 79 30
SonarUnit 3 245 27 10
SonarUnit 4 245 -27 -10
SonarUnit 5 227 -79 -30
SonarUnit 6 193 -119 -50
SonarUnit 7 147 -136 -90
SonarUnit 8 -144 -136 -90
SonarUnit 9 -189 -119 -130
SonarUnit 10 -223 -79 -150
SonarUnit 11 -241 -27 -170
SonarUnit 12 -241 27 170
SonarUnit 13 -223 79 150
SonarUnit 14 -189 119 130
SonarUnit 15 -144 136 90
