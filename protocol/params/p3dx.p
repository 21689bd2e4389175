; p3d robot parameter file for the Pioneer 3-DX ("p3dx").
; Written for p3d in ARIA's .p format; values are the manufacturer's published figures
; (see protocol.md §5). Keywords are case-insensitive; text after ';' is a comment.
ConfigVersion 2.0

Section General settings
Class Pioneer
Subclass p3dx
RobotRadius 250
RobotDiagonal 120
RobotWidth 425
RobotLength 511
RobotLengthFront 210
RobotLengthRear 301
Holonomic true
MaxRVelocity 500
MaxVelocity 2200
MaxLatVelocity 0
HasMoveCommand true
RequestIOPackets false
RequestEncoderPackets false
SwitchToBaudRate 38400

Section Conversion factors
AngleConvFactor 0.00153   ; rad per 1/4096 turn, as ARIA's files round it
DistConvFactor 0.485
VelConvFactor 1.0
RangeConvFactor 1.0
DiffConvFactor 0.0056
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
SonarUnit 0 69 136 90
SonarUnit 1 114 119 50
SonarUnit 2 148 78 30
SonarUnit 3 166 27 10
SonarUnit 4 166 -27 -10
SonarUnit 5 148 -78 -30
SonarUnit 6 114 -119 -50
SonarUnit 7 69 -136 -90
SonarUnit 8 -157 -136 -90
SonarUnit 9 -203 -119 -130
SonarUnit 10 -237 -78 -150
SonarUnit 11 -255 -27 -170
SonarUnit 12 -255 27 170
SonarUnit 13 -237 78 150
SonarUnit 14 -203 119 130
SonarUnit 15 -157 136 90
